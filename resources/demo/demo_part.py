"""SpectraCAD demo scene: a handheld colour meter (body, grip, button, lens ring, lens).

A cadquery script, loaded by ``cad.load(path, allow_scripts=True)``; its STEP export,
``demo_part.step`` next to it, is regenerated with::

    .venv/bin/python resources/demo/demo_part.py

Units are millimetres. The body is a filleted block with a domed top (the intersection with a
large sphere), so the scene has planes, cylinders, tori, spheres and blends: every kind of
surface the shading frames must handle.
"""

from pathlib import Path

import cadquery as cq

LENGTH, WIDTH, HEIGHT = 120.0, 56.0, 24.0  # body footprint and height at the rim, mm
DOME_RADIUS = 260.0  # radius of the sphere that rounds the top face
EDGE_FILLET = 9.0  # vertical edges
TOP_FILLET = 4.0  # rim of the domed top


def body() -> cq.Workplane:
    block = (cq.Workplane("XY").box(LENGTH, WIDTH, HEIGHT + 12, centered=(True, True, False))
             .edges("|Z").fillet(EDGE_FILLET))
    dome = cq.Workplane("XY").sphere(DOME_RADIUS).translate((0, 0, HEIGHT + 6 - DOME_RADIUS))
    shell = block.intersect(dome).faces(">Z").edges().fillet(TOP_FILLET)
    button_well = (cq.Workplane("XY").workplane(offset=HEIGHT - 4).center(18, 0)
                   .circle(8.5).extrude(20))
    lens_bore = cq.Workplane("YZ").workplane(offset=LENGTH / 2 - 6).center(0, HEIGHT / 2) \
        .circle(11).extrude(10)
    return shell.cut(button_well).cut(lens_bore)


def grip() -> cq.Workplane:
    """A rubber band around the waist of the body, proud of its sides by 0.8 mm."""
    def rounded(grow: float, z0: float, h: float) -> cq.Workplane:
        return (cq.Workplane("XY").workplane(offset=z0).rect(LENGTH + 2 * grow, WIDTH + 2 * grow)
                .extrude(h).edges("|Z").fillet(EDGE_FILLET + grow))

    return rounded(0.8, 6.0, 9.0).cut(rounded(-0.5, 5.0, 11.0))


def button() -> cq.Workplane:
    return (cq.Workplane("XY").workplane(offset=HEIGHT - 4).center(18, 0).circle(7.5)
            .extrude(7.5).faces(">Z").edges().fillet(2.5))


def lens_ring() -> cq.Workplane:
    return (cq.Workplane("YZ").workplane(offset=LENGTH / 2 - 6).center(0, HEIGHT / 2)
            .circle(11).circle(8).extrude(8).faces(">X").edges().fillet(0.8))


def lens() -> cq.Workplane:
    """Plano-convex lens: a disc with a spherical front, revolved about the optical (x) axis."""
    x0 = LENGTH / 2 - 6
    profile = (cq.Workplane("XZ").moveTo(x0, 0).lineTo(x0, 8).lineTo(x0 + 4.5, 8)
               .threePointArc((x0 + 6.2, 4.5), (x0 + 6.8, 0)).close())
    return profile.revolve(360, (x0, 0, 0), (x0 + 1, 0, 0)).translate((0, 0, HEIGHT / 2))


def assembly() -> cq.Assembly:
    assy = cq.Assembly(name="colour_meter")
    assy.add(body(), name="body", color=cq.Color(0.80, 0.82, 0.85))
    assy.add(grip(), name="grip", color=cq.Color(0.10, 0.10, 0.12))
    assy.add(button(), name="button", color=cq.Color(0.85, 0.15, 0.10))
    assy.add(lens_ring(), name="lens_ring", color=cq.Color(0.55, 0.55, 0.58))
    assy.add(lens(), name="lens", color=cq.Color(0.05, 0.08, 0.12))
    return assy


result = assembly()

def check(assy: cq.Assembly) -> None:
    """Refuse to export a part the kernel finds invalid (it would load with repairs)."""
    for name, part in ((c.name, c.obj) for c in assy.children):
        shape = part.val()
        if not shape.isValid() or len(part.solids().vals()) != 1:
            raise RuntimeError(f"demo part {name!r} is not one valid solid")


if __name__ == "__main__":
    check(result)
    out = Path(__file__).with_suffix(".step")
    result.export(str(out), exportType="STEP")
    print(f"wrote {out}")
