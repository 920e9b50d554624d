"""Ready-made skeletons: the generic horse and a mocap-compatible human.

``horse`` is defined in the private module :mod:`._horse` and ``human`` in
:mod:`._human`, so that no function of this package has the name of one of its
modules. The old module paths (``fauna_nb.model.presets.horse`` and
``.human``, from before the rename) still import: they are registered as
aliases of the private modules.
"""

from __future__ import annotations

import sys as _sys

from . import _horse, _human
from ._horse import horse
from ._human import human

# imports written before the rename (``from fauna_nb.model.presets.horse import ...``)
_sys.modules.setdefault(__name__ + ".horse", _horse)
_sys.modules.setdefault(__name__ + ".human", _human)

__all__ = ["horse", "human"]
