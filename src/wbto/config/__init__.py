"""Config files: JSON schemas (package data) and validation with friendly messages."""
from .validate import ConfigError, check, config_dir, load_config, schema, validate_all

__all__ = ["ConfigError", "check", "config_dir", "load_config", "schema", "validate_all"]
