"""Task configuration: one YAML file per task in ``tasks/``, validated against a schema.

A task file is a nested mapping. Every key must be known to the schema below (an unknown key is an
error naming the key and the file) and every value must have the right type and lie in its range.
Values left out take the schema default. ``--set key=value`` overrides use dotted keys
(``game.pursuer_u_max=1.5``) and are validated the same way; presets (``presets:`` in the task file)
and ablations are named bundles of such overrides.

A task file may inherit another's values: ``base: NAME`` (a task in the same folder as the file) or
``base: PATH`` (relative to the file). The file's mapping is merged over its base's raw mapping before
validation: a section merges key by key (``train.cuda`` too), ``presets`` merges by preset name, and
everything else is a value that replaces the base's (a list or a preset's whole body included). Bases may
have bases. ``base`` itself is not part of the resolved config (so it leaves ``config_hash`` alone); the
files the values came from are listed in ``_meta["bases"]``, nearest first.

The package: ``schema`` (the keys), ``validate`` (the checks), ``load`` (files, bases, overrides); the names below
are its interface.
"""

from pewarp.config.load import (TASKS_DIR, check_minibatches, error_line, key_source, load_task, merge_bases,
                                read_task_file, resolve, task_path)
from pewarp.config.schema import ABLATIONS, HASHED_WHEN_SET, RETIRED, SCHEMA, STAGES, TEACHER_KEYS, ConfigError
from pewarp.config.validate import (config_hash, drop_retired, fill_defaults, parse_override,
                                    scaled_stages, schema_field, set_dotted, train_sizes)
from pewarp.fields import F, Field

__all__ = ["ABLATIONS", "HASHED_WHEN_SET", "RETIRED", "SCHEMA", "STAGES", "TASKS_DIR", "TEACHER_KEYS", "ConfigError", "F",
           "Field", "check_minibatches", "config_hash", "drop_retired", "error_line", "fill_defaults", "key_source",
           "load_task", "merge_bases", "parse_override", "read_task_file", "resolve", "scaled_stages", "schema_field",
           "set_dotted", "task_path", "train_sizes"]
