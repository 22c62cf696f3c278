"""The BiFold paper's annotation pipeline for bimanual actions, on our garment meshes.

Pure logic (stdlib only, like the rest of `tasks`): canonical coordinates per vertex
(`canonical`), semantic locations by thresholding them (`semantic`, words in `locations`),
Algorithm 1 (`heuristics`), the appendix's templates (`templates`) and the whole pipeline
from grasps to an instruction (`annotate`). Finer named parts are in `parts`. How each step
maps onto the paper: docs/bimanual.md.
"""

from tasks.bimanual.annotate import Annotation, annotate, annotate_grasps, with_one_arm
from tasks.bimanual.canonical import canonical_coordinates
from tasks.bimanual.heuristics import BRANCHES, Common, NoCommonLocation, common_location
from tasks.bimanual.locations import PickerLocation, opposite
from tasks.bimanual.parts import grasp_part, vertex_parts
from tasks.bimanual.semantic import picker_location, place_vertices, vertex_location
from tasks.bimanual.templates import PAPER_TABLES, template_set, templates

__all__ = [
    "BRANCHES",
    "PAPER_TABLES",
    "Annotation",
    "Common",
    "NoCommonLocation",
    "PickerLocation",
    "annotate",
    "annotate_grasps",
    "canonical_coordinates",
    "common_location",
    "grasp_part",
    "opposite",
    "picker_location",
    "place_vertices",
    "template_set",
    "templates",
    "vertex_location",
    "vertex_parts",
    "with_one_arm",
]
