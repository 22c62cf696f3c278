"""Garment mesh quality: the scipy-based mesher (harness.sim.polygon_mesher) beside Triangle.

For every garment kind at several resolutions, prints per mesher: vertex count, minimum
angle, 5th-percentile angle (over all triangle corners' per-triangle minimum), share of
triangles whose minimum angle is below 30 deg, edge length mean and standard deviation
relative to the target edge length, mesh area over polygon area, and time. The Triangle
column is the mesher fold-harness used until December 2026, rebuilt here from the same
resampled outline with the same switches (min angle 30 deg, max area 1.2 x equilateral);
it runs only when the `triangle` package is installed (it is no longer a dependency).
Run:

    python benchmarks/mesh_quality.py [--resolutions 9 17 25]
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import numpy as np

from harness.sim.garments import GARMENT_KINDS, garment_mesh, resample_outline, scaled_outline
from harness.sim.outlines import GARMENT_OUTLINES
from harness.sim.polygon_mesher import min_angles

SIZES = {"tshirt": (0.5, 0.42), "trousers": (0.4, 0.55), "skirt": (0.45, 0.4),
         "top": (0.4, 0.45)}
Mesher = Callable[[str, float, float, int], tuple[np.ndarray, np.ndarray]]


def scipy_mesher(kind: str, w: float, h: float, n: int) -> tuple[np.ndarray, np.ndarray]:
    mesh = garment_mesh(kind, w, h, n)
    return mesh.vertices[:, :2], mesh.faces


def triangle_mesher(kind: str, w: float, h: float, n: int) -> tuple[np.ndarray, np.ndarray]:
    import triangle  # optional: only for this comparison

    outline = GARMENT_OUTLINES[kind]()
    scale = np.array([w, h])
    edge = max(w, h) / (n - 1)
    boundary = resample_outline(outline.points * scale, outline.fixed, edge)
    kps = outline.keypoints * scale
    interior = np.array([p for p in kps
                         if not np.any(np.all(np.isclose(boundary, p, atol=1e-12), axis=1))])
    nb = len(boundary)
    segments = np.stack([np.arange(nb), (np.arange(nb) + 1) % nb], axis=1)
    pslg = {"vertices": boundary if interior.size == 0 else np.vstack([boundary, interior]),
            "segments": segments}
    max_area = 1.2 * np.sqrt(3.0) / 4.0 * edge**2
    result = triangle.triangulate(pslg, f"pq30a{max_area:.12g}Q")
    return np.asarray(result["vertices"], float), np.asarray(result["triangles"], np.int64)


def polygon_area(p: np.ndarray) -> float:
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def mesh_area(xy: np.ndarray, faces: np.ndarray) -> float:
    a, b, c = xy[faces[:, 0]], xy[faces[:, 1]], xy[faces[:, 2]]
    u, v = b - a, c - a
    return float(0.5 * np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]).sum())


def measure(mesher: Mesher, kind: str, n: int) -> dict[str, float]:
    w, h = SIZES[kind]
    t0 = time.perf_counter()
    xy, faces = mesher(kind, w, h, n)
    seconds = time.perf_counter() - t0
    target = max(w, h) / (n - 1)
    pairs = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), 1)
    edges = np.unique(pairs, axis=0)
    rel = np.linalg.norm(xy[edges[:, 0]] - xy[edges[:, 1]], axis=1) / target
    mins = min_angles(xy, faces)
    outline, _ = scaled_outline(kind, w, h)
    return {"V": len(xy), "min": mins.min(), "p5": np.percentile(mins, 5),
            "lt30": 100.0 * np.mean(mins < 30.0), "lt25": 100.0 * np.mean(mins < 25.0),
            "mean": rel.mean(), "std": rel.std(),
            "area": mesh_area(xy, faces) / polygon_area(outline), "ms": 1e3 * seconds}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--resolutions", type=int, nargs="+", default=[9, 17, 25])
    args = parser.parse_args()
    meshers: dict[str, Mesher] = {"scipy": scipy_mesher}
    try:
        import triangle  # noqa: F401
        meshers = {"triangle": triangle_mesher, **meshers}
    except ImportError:
        print("triangle is not installed: only the scipy mesher is measured")
    print("| kind | n | mesher | vertices | min angle | p5 angle | < 30 deg | < 25 deg "
          "| edge mean / target | edge std / target | area / polygon | ms |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for kind in GARMENT_KINDS:
        for n in args.resolutions:
            for name, mesher in meshers.items():
                r = measure(mesher, kind, n)
                print(f"| {kind} | {n} | {name} | {r['V']} | {r['min']:.1f} | {r['p5']:.1f} "
                      f"| {r['lt30']:.1f} % | {r['lt25']:.1f} % | {r['mean']:.3f} "
                      f"| {r['std']:.3f} | {r['area']:.5f} | {r['ms']:.0f} |")


if __name__ == "__main__":
    main()
