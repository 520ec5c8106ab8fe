"""wbto: whole-body trajectory optimization of humanoid motions, a reproducible pipeline."""
__version__ = "0.1.0"
