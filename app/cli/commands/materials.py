"""``spectracad materials``: the bundled material library."""

from __future__ import annotations


def register(sub) -> None:
    p = sub.add_parser("materials", help="list the bundled materials", description=__doc__)
    p.set_defaults(func=run)


def run(args) -> int:
    import spectral

    for name in spectral.material_names():
        m = spectral.load_material(name)
        kind = "isotropic" if m.isotropic else "anisotropic"
        print(f"{name:18s} {m.n_bands:2d} bands, {kind}, grid {m.grid.describe()}")
    return 0
