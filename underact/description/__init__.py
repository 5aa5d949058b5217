"""Hand descriptions: URDF / xacro plus underact annotations → a validated HandDescription.

Pure data: nothing here imports Pinocchio. The annotation format is documented in
``docs/hand-format.md``; :func:`schema_markdown` renders its attribute tables.
"""

from underact.description.parse import load_hand, load_hand_from_text, trusted_mesh_folders
from underact.description.schema import NAMESPACE, schema_markdown
from underact.description.types import (
    MOTIONS,
    PAD_SHAPES,
    HandDescription,
    JointAnnotation,
    PadAnnotation,
    ParamValue,
    Pulley,
    SourceLocation,
    TendonAnnotation,
    UrdfJoint,
    Vector3,
    ViaPoint,
)
from underact.description.write import write_annotations

__all__ = [
    "MOTIONS",
    "NAMESPACE",
    "PAD_SHAPES",
    "HandDescription",
    "JointAnnotation",
    "PadAnnotation",
    "ParamValue",
    "Pulley",
    "SourceLocation",
    "TendonAnnotation",
    "UrdfJoint",
    "Vector3",
    "ViaPoint",
    "load_hand",
    "load_hand_from_text",
    "schema_markdown",
    "trusted_mesh_folders",
    "write_annotations",
]
