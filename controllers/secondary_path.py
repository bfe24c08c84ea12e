"""The public name of secondary-path identification: see :mod:`controllers.identification`.

``from controllers.secondary_path import SecondaryPath, identify_secondary_path`` keeps working;
the procedure, its estimators and its file format live in the :mod:`controllers.identification`
package.
"""

from .identification import (
    SecondaryPath,
    clear_cache,
    default_force_unit,
    identification_config,
    identify_secondary_path,
    resolve_cache_dir,
)

__all__ = [
    "SecondaryPath",
    "identify_secondary_path",
    "identification_config",
    "clear_cache",
    "resolve_cache_dir",
    "default_force_unit",
]
