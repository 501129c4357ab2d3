"""Errors and warnings of the scan importer."""

from __future__ import annotations

from clipnav.sim.errors import ClipNavError


class ScanImportError(ClipNavError):
    """A scan cannot be imported: unreadable or empty mesh, wrong up axis, a ``.house``
    that does not match the mesh, a bad level, an existing output directory."""


class ScanImportWarning(UserWarning):
    """Something was imported with a fallback (a missing texture drawn as a flat colour,
    undecodable Basis textures, vertex colours quantised); also listed in the summary."""
