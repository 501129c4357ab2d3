"""Scan importer: Matterport3D / HM3D / any textured mesh (+ ``.house``) -> scene directory.

from clipnav.sim.importer import ImportConfig, import_scene
summary = import_scene(ImportConfig(mesh=Path("ac26ZMwG7aT.glb"), out=Path("scenes/ac26")))
print(summary.text())
"""

from clipnav.sim.importer.config import DEFAULT_MAX_FACES, DEFAULT_MAX_TEXTURE, ImportConfig
from clipnav.sim.importer.convert import import_scene
from clipnav.sim.importer.errors import ScanImportError, ScanImportWarning
from clipnav.sim.importer.summary import ImportSummary

__all__ = [
    "DEFAULT_MAX_FACES",
    "DEFAULT_MAX_TEXTURE",
    "ImportConfig",
    "ImportSummary",
    "ScanImportError",
    "ScanImportWarning",
    "import_scene",
]
