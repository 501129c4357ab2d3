"""The one exception hierarchy of clipnav; every error raised on purpose derives from it."""

from __future__ import annotations


class ClipNavError(Exception):
    """Base class of every error clipnav raises on purpose."""


class ConfigError(ClipNavError, ValueError):
    """A configuration value is out of range or of the wrong kind."""


class SceneError(ClipNavError):
    """A scene directory is missing, malformed or does not compile."""


class RenderError(ClipNavError):
    """Offscreen rendering could not be set up."""


class NavMapError(ClipNavError):
    """A point is outside the navigable map, inside an obstacle, or unreachable."""


class ControlError(ClipNavError):
    """The controller was asked for something it cannot do."""


class NavMapCacheError(NavMapError):
    """A navmap cache file is unreadable (not an .npz, truncated, keys missing)."""


class MissingDependencyError(ClipNavError, ImportError):
    """An optional dependency is not installed; the message says what to install."""
