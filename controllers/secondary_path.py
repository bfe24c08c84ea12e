"""The public name of secondary-path identification: see :mod:`controllers.identification`.

``from controllers.secondary_path import SecondaryPath, identify_secondary_path`` keeps working;
the procedure, its estimators and its file format live in the :mod:`controllers.identification`
package.
"""

from . import identification
from .identification import *  # noqa: F403

__all__ = list(identification.__all__)
