"""BiFold's released bimanual dataset (Barbany et al., ICRA 2025) as harness datasets.

The only place where the official layout and the VR-Folding recording's y-up frame
appear (docs/architecture.md, "Conventions"). See docs/bimanual.md, "Training on the
BiFold dataset".

    layout      the official file tree read as its loader reads it (CSV rows, renders,
                camera matrices, the zarr's vertices, the projection)
    importer    one harness episode per official sequence (`import_bifold`)
    cli         `harness import-bifold SOURCE --out DIR`
"""
