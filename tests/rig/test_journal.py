"""Journal (SQLite WAL) and image store: atomic steps, no duplicates, crash safety."""

import os
import signal
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from rig.errors import RigError
from rig.journal import Dark, Journal, Sample, find_journal
from rig.store import ImageStore, write_atomic

BANDS = (0, 1, 2)


def _samples(step, pose=5):
    return [Sample(step, b, pose, 10.0 * b + step, 0.1, (0, 1), 0, 1.5 * step) for b in BANDS]


def test_step_round_trip_and_wal_mode(tmp_path):
    with Journal(tmp_path) as j:
        assert j.db.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
        j.set_meta(plan={"a": [1, 2]}, seed=7)
        j.commit_step(0, 5, _samples(0), [Dark(0, 1, 100.5, "darks/x.npy")], t_start=0.0,
                      t_end=2.0, state={"t": 2.0})
        assert j.done_steps() == {0}
        assert j.samples() == _samples(0)
        assert j.darks(0) == [Dark(0, 1, 100.5, "darks/x.npy")]
        assert j.last_state() == {"t": 2.0}
    with Journal(tmp_path) as j:                      # reopened: everything is there
        assert j.meta("plan") == {"a": [1, 2]} and j.meta("seed") == 7
        assert j.meta("missing", "d") == "d"


def test_duplicate_step_is_refused_and_leaves_no_trace(tmp_path):
    with Journal(tmp_path) as j:
        j.commit_step(0, 5, _samples(0), t_start=0, t_end=1, state={})
        with pytest.raises(RigError, match="already in the journal"):
            j.commit_step(0, 5, _samples(0), t_start=0, t_end=1, state={})
        assert len(j.samples()) == len(BANDS)


def test_a_failing_step_commits_nothing(tmp_path):
    with Journal(tmp_path) as j:
        bad = _samples(1) + [_samples(1)[0]]          # duplicate (step, band) inside the step
        with pytest.raises(RigError):
            j.commit_step(1, 5, bad, t_start=0, t_end=1, state={})
        assert j.done_steps() == set() and j.samples() == []


def test_find_journal_names_what_it_expected(tmp_path):
    with pytest.raises(RigError, match="no acquisition journal"):
        find_journal(tmp_path)
    Journal(tmp_path).close()
    assert find_journal(tmp_path / "journal.sqlite") == tmp_path


def test_store_discards_orphans_of_uncommitted_steps(tmp_path):
    store = ImageStore(tmp_path)
    keep = store.put(store.frame_name(0, 1, 2), np.ones((2, 2), np.uint16))
    orphan = store.put(store.frame_name(3, 1, 2), np.ones((2, 2), np.uint16))
    dark_keep = store.put(store.dark_name(0, 1), np.zeros((2, 2)))
    dark_orphan = store.put(store.dark_name(0, 2), np.zeros((2, 2)))
    (tmp_path / "images" / "half.npy.tmp").write_bytes(b"\x93NUMPY")
    assert store.discard_uncommitted({0}, {dark_keep}) == 3
    assert (tmp_path / keep).exists() and (tmp_path / dark_keep).exists()
    assert not (tmp_path / orphan).exists() and not (tmp_path / dark_orphan).exists()
    np.testing.assert_array_equal(store.get(keep), 1)


_WRITER = textwrap.dedent("""
    import sys, numpy as np
    from rig.journal import Journal, Sample
    from rig.store import ImageStore
    run = sys.argv[1]
    j, store = Journal(run), ImageStore(run)
    print("ready", flush=True)
    for step in range(100000):
        names = tuple(store.put(store.frame_name(step, b, 0), np.full((64, 64), step, np.uint16))
                      for b in range(3))
        j.commit_step(step, step, [Sample(step, b, step, float(step), 0.0, (0,), 0, 0.0, (n,))
                                   for b, n in enumerate(names)], t_start=0, t_end=0, state={})
""")


@pytest.mark.parametrize("delay_s", [0.3, 0.7])
def test_kill_9_leaves_whole_steps_only(tmp_path, delay_s):
    proc = subprocess.Popen([sys.executable, "-c", _WRITER, str(tmp_path)],
                            stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "ready"
    try:
        proc.wait(delay_s)
    except subprocess.TimeoutExpired:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    with Journal(tmp_path) as j:
        done = j.done_steps()
        assert done == set(range(len(done))) and done      # contiguous, no gap
        samples = j.samples()
    assert len(samples) == 3 * len(done)
    store = ImageStore(tmp_path)
    for s in samples:                                      # every committed file is whole
        np.testing.assert_array_equal(store.get(s.images[0]), s.step)
    store.discard_uncommitted(done, set())
    assert not list((tmp_path / "images").glob("*.tmp"))


def test_write_atomic_replaces_whole_files(tmp_path):
    p = tmp_path / "a.npy"
    write_atomic(p, np.arange(3))
    write_atomic(p, np.arange(5))
    np.testing.assert_array_equal(np.load(p), np.arange(5))
    assert not list(tmp_path.glob("*.tmp"))


def test_bind_replaces_the_description_in_one_transaction_and_never_after_a_step(tmp_path):
    from rig.errors import RigError
    from rig.journal import Journal, Sample

    with Journal(tmp_path) as j:
        j.set_meta(out="old.h5", simulation={"seed": 1})
        j.bind(plan={"p": 1}, instrument="camera", sample="A")
        assert j.meta("plan") == {"p": 1} and j.meta("simulation") is None
        j.commit_step(0, 0, [Sample(0, 0, 0, 1.0, 0.1, (0,), 0, 0.0)], t_start=0.0,
                      t_end=1.0, state={})
        with pytest.raises(RigError, match="already holds measured steps"):
            j.bind(plan={"p": 2})
        assert j.meta("plan") == {"p": 1}
