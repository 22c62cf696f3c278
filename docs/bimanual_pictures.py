"""Draw each cloth kind's semantic regions for docs/bimanual.md (docs/images/bimanual-*.png).

Per kind, two panels over the flat rest mesh: (left) the four semantic locations that feed
Algorithm 1 (`tasks.bimanual.semantic`, the official 0.5 cuts), each vertex coloured by its
location; (right) the named parts of `tasks.bimanual.parts`. Faces take the colour of the
majority of their vertices, so the cut lines show as the colour boundaries.

    python docs/bimanual_pictures.py            # writes docs/images/bimanual-<kind>.png

Needs matplotlib (the `pictures` extra). Deterministic: meshes and colours are fixed.
"""

from __future__ import annotations

import argparse
import io
from collections import Counter
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
from matplotlib.collections import PolyCollection
from matplotlib.patches import Patch
from PIL import Image

from harness.sim.garments import CLOTH_KINDS, make_cloth_mesh
from tasks.bimanual.canonical import canonical_coordinates
from tasks.bimanual.heuristics import SLEEVED_KINDS
from tasks.bimanual.parts import part_names, vertex_parts
from tasks.bimanual.semantic import vertex_location

# Sizes within the task ranges (tasks/cloth.py), at the default preset's resolution.
SIZES = {"square": (0.32, 0.32), "rectangle": (0.34, 0.26), "tshirt": (0.45, 0.32),
         "trousers": (0.24, 0.32), "skirt": (0.32, 0.26), "top": (0.3, 0.34)}
VERTICES_PER_SIDE = 17
QUADRANT_COLOURS = {"top left": "#4e79a7", "top right": "#f28e2b",
                    "bottom left": "#59a14f", "bottom right": "#e15759"}
PART_PALETTE = ("#b07aa1", "#76b7b2", "#edc948", "#ff9da7", "#9c755f")
BODY_COLOUR = "#d9d9d9"


def draw(kind: str, out: Path) -> Path:
    width, height = SIZES[kind]
    mesh = make_cloth_mesh(kind, width, height, VERTICES_PER_SIDE)
    canonical = canonical_coordinates(mesh.vertices, width, height)
    quadrants = [f"{loc.vertical} {loc.horizontal}" for loc in
                 (vertex_location(canonical, i, kind) for i in range(mesh.num_vertices))]
    parts = list(vertex_parts(canonical, kind))
    names = part_names(kind)
    part_colours = {n: PART_PALETTE[i] for i, n in enumerate(names[:-1])} | {names[-1]:
                                                                              BODY_COLOUR}
    fig, axes = plt.subplots(1, 2, figsize=(8.0, 3.0), dpi=100)
    names_shown = {k: k for k in QUADRANT_COLOURS}
    if kind in SLEEVED_KINDS:  # a pick here reads as a sleeve (Algorithm 1's sleeve flag)
        names_shown |= {"top left": "top left = left sleeve", "top right":
                        "top right = right sleeve"}
    _panel(axes[0], mesh, quadrants, QUADRANT_COLOURS, f"{kind}: semantic locations",
           names_shown)
    _panel(axes[1], mesh, parts, part_colours, f"{kind}: parts", {k: k for k in names})
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png")
    plt.close(fig)
    # A 64-colour palette keeps the committed pictures small (a few flat colours + edges).
    image = Image.open(buffer).convert("RGB").quantize(colors=64, method=Image.Quantize.MEDIANCUT)
    image.save(out, optimize=True)
    return out


def _panel(ax, mesh, labels: list[str], colours: dict[str, str], title: str,
           legend: dict[str, str]) -> None:
    xy = mesh.vertices[:, :2]
    face_labels = [Counter(labels[i] for i in f).most_common(1)[0][0] for f in mesh.faces]
    ax.add_collection(PolyCollection(xy[mesh.faces], facecolors=[colours[k] for k in
                                                                 face_labels],
                                     edgecolors="white", linewidths=0.4, alpha=0.55))
    ax.scatter(xy[:, 0], xy[:, 1], s=7, c=[colours[k] for k in labels], zorder=3)
    present = [k for k in colours if k in labels]
    ax.legend(handles=[Patch(color=colours[k], label=legend[k]) for k in present], loc="upper left",
              bbox_to_anchor=(1.0, 1.0), fontsize=7, frameon=False)
    ax.set_title(title, fontsize=8)
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.axis("off")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out-dir", type=Path, default=Path("docs/images"))
    parser.add_argument("--kinds", nargs="+", default=list(CLOTH_KINDS), choices=CLOTH_KINDS)
    args = parser.parse_args(argv)
    for kind in args.kinds:
        print(draw(kind, args.out_dir / f"bimanual-{kind}.png"))


if __name__ == "__main__":
    main()
