"""Compare golden outputs: bit-identical, or within the tolerance of issue 11.

    python -m tests.golden.compare REFERENCE_DIR CANDIDATE_DIR

An output passes when its array is bit-identical to the reference; a float output whose
summation order legitimately changed may instead differ by at most ``REL_TOL`` of the
reference's largest magnitude, and an XYZ image by at most ``DE00_TOL`` ΔE00.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

REL_TOL = 1e-6
#: integer outputs allowed to move by this many levels, and why: the six-primary outputs come
#: from the compiled active-set solve and the fused display pass (issue 13: linear all-free
#: solve, polynomial inverse gamma), which equal the reference to float rounding (drives within
#: 6e-8, signals within 1 ulp), so a quantised level can flip where a value sits on a boundary
INTEGER_LEVELS = {"six_signals": 1, "six_srgb": 1}
DE00_TOL = 1e-3


@dataclass(frozen=True)
class Outcome:
    case: str
    key: str
    identical: bool
    max_rel: float
    de00_max: float | None
    ok: bool
    why: str = ""

    def line(self) -> str:
        state = "identical" if self.identical else f"max rel {self.max_rel:.2e}"
        de = "" if self.de00_max is None else f", ΔE00 max {self.de00_max:.2e}"
        return f"{'ok ' if self.ok else 'BAD'} {self.case}:{self.key}: {state}{de} {self.why}".rstrip()


def _de00_max(ref: np.ndarray, new: np.ndarray) -> float:
    import colour

    white = colour.xy_to_XYZ(colour.CCS_ILLUMINANTS["CIE 1931 2 Degree Standard Observer"]["D65"]) * 100
    lab_r = colour.XYZ_to_Lab(ref.reshape(-1, 3) / 100, white / 100)
    lab_n = colour.XYZ_to_Lab(new.reshape(-1, 3) / 100, white / 100)
    return float(np.max(colour.delta_E(lab_r, lab_n, method="CIE 2000"), initial=0.0))


def compare_arrays(case: str, key: str, ref: np.ndarray, new: np.ndarray) -> Outcome:
    if ref.shape != new.shape or ref.dtype != new.dtype:
        return Outcome(case, key, False, np.inf, None, False,
                       f"shape/dtype {ref.shape} {ref.dtype} -> {new.shape} {new.dtype}")
    if np.array_equal(ref, new, equal_nan=True):
        return Outcome(case, key, True, 0.0, None, True)
    if ref.dtype.kind != "f":
        levels = int(np.max(np.abs(ref.astype(np.int64) - new.astype(np.int64)), initial=0))
        allowed = INTEGER_LEVELS.get(key, 0)
        if levels <= allowed:
            return Outcome(case, key, False, 0.0, None, True, f"within {allowed} level (six-primary solve)")
        return Outcome(case, key, False, np.inf, None, False, f"integer output changed by {levels} levels")
    scale = float(np.max(np.abs(ref), initial=0.0)) or 1.0
    max_rel = float(np.max(np.abs(ref.astype(float) - new.astype(float)))) / scale
    de = _de00_max(ref, new) if key.endswith("XYZ") and ref.shape[-1] == 3 else None
    ok = max_rel <= REL_TOL and (de is None or de <= DE00_TOL)
    return Outcome(case, key, False, max_rel, de, ok)


def compare_dirs(ref_dir: Path, new_dir: Path, cases=None) -> list[Outcome]:
    """Every output of every reference case (or of ``cases``) against the candidate's."""
    out = []
    for ref_path in sorted(Path(ref_dir).glob("*.npz")):
        case = ref_path.stem
        if cases is not None and case not in cases:
            continue
        ref, new = np.load(ref_path), np.load(Path(new_dir) / ref_path.name)
        missing = set(ref.files) ^ set(new.files)
        for key in sorted(missing):
            out.append(Outcome(case, key, False, np.inf, None, False, "present in only one of the two"))
        for key in sorted(set(ref.files) & set(new.files)):
            out.append(compare_arrays(case, key, ref[key], new[key]))
    return out


if __name__ == "__main__":
    results = compare_dirs(Path(sys.argv[1]), Path(sys.argv[2]))
    for r in results:
        print(r.line())
    bad = [r for r in results if not r.ok]
    print(f"{len(results) - len(bad)} of {len(results)} outputs pass; "
          f"{sum(r.identical for r in results)} bit-identical")
    sys.exit(1 if bad else 0)
