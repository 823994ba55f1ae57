"""The settings schema as a Markdown table: ``python -m app.core.settings_doc`` (docs/settings.md).

One row per field: section, field, type, range, default, what a change re-runs, meaning.
A test keeps docs/settings.md equal to this output.
"""

from __future__ import annotations

import json
import sys

from app.core.settings import FORMAT, VERSION, RenderSettings, Stage

RERUNS = {
    Stage.LOAD: "load the part, then everything",
    Stage.TESSELLATE: "re-tessellate, ray cast, shade, relight, display",
    Stage.RAYCAST: "ray cast, shade, relight, display",
    Stage.SHADE: "shade, relight, display (no ray casting)",
    Stage.RELIGHT: "relight, display (no ray casting, no table lookup)",
    Stage.DISPLAY: "display only",
}


def markdown_table() -> str:
    head = ["| section | field | type | range | default | a change re-runs | meaning |",
            "|---|---|---|---|---|---|---|"]
    rows = [f"| `{r['section']}` | `{r['field']}` | {r['type']} | {r['range'] or '–'} | "
            f"`{json.dumps(r['default'])}` | {RERUNS[Stage(r['invalidates'])]} | {r['doc']} |"
            for r in RenderSettings.schema_rows()]
    return "\n".join(head + rows)


def document() -> str:
    return f"""# Settings schema

`spectracad render --settings view.json`, File ▸ Export ▸ Settings, the GUI's models and
`Pipeline.update()` share one schema, declared once in `app/core/settings.py` (this page is
generated from it by `python -m app.core.settings_doc`; a test keeps it current).

A settings file is JSON: `{{"format": "{FORMAT}", "version": {VERSION}, "scene": {{…}}, "view": {{…}},
"lights": {{…}}, "spectral": {{…}}, "display": {{…}}, "quality": {{…}}}}`. Sections or fields left out
take their defaults. Version-1 files (flat keys, as written before the sections) are migrated
on reading. Every problem is reported as one line naming the file, the field and what was
expected; an unknown key names the nearest valid one.

Illuminants, priors and noise are typed specs parsed by `spectral.core.specs` (`IlluminantSpec`,
`PriorSpec`, `NoiseSpec`), which own the ranges: `blackbody:<K>` 100–100 000 K, `D:<CCT>`
4000–25 000 K, `markov:<ρ>` with ρ in [0, 1). The GUI takes its slider and spin-box ranges
from there.

In Python, `settings.spectral.illuminant` and the flat `settings.illuminant` are the same
value (flat names exist for every field except the sections `lights` and `display`);
`settings.with_(illuminant="A", display="P3")` returns a changed copy, and
`Pipeline.update(settings)` (or `update(**changes)`) is the pipeline's one input.

{markdown_table()}
"""


if __name__ == "__main__":
    sys.stdout.write(document())
