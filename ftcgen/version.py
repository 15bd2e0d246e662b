"""The one version string: hatchling reads it for the wheel, the banner of every emitted file prints it."""

__version__ = "0.1.0"
