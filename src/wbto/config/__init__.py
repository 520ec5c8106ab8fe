"""Config files: JSON schemas (package data) and validation with friendly messages."""
from .validate import (ConfigError, check, check_robot_model, config_dir, load_config, parse_yaml,
                       read_yaml, schema, stop_message, validate_all)

__all__ = ["ConfigError", "check", "check_robot_model", "config_dir", "load_config", "parse_yaml",
           "read_yaml", "schema", "stop_message", "validate_all"]
