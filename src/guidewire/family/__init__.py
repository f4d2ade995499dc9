"""A family of aortic arches for training and testing controllers on anatomies they have not seen.

:mod:`guidewire.family.anatomy` draws the geometry of one arch of a given seed: its type (I, II, III by
how far the brachiocephalic trunk leaves below the top of the arch), the two bovine forms (the left
common carotid from one ostium with the trunk, or from the trunk itself), arch radius, vessel diameters and branch directions, each from a typed
range. :mod:`guidewire.family.sets` names disjoint seed sets (training, selection, test) and builds
their arches. The fixed arch of ``params.yaml`` stays the pipeline's default; the family is the input of
the generalisation study (``generalisation/``).
"""

from guidewire.family.anatomy import ARCH_TYPES, ArchDraw, FamilyConfig, bct_drop_lcca_diameters, draw_arch
from guidewire.family.sets import ArchSets, SetRange

__all__ = ["ARCH_TYPES", "ArchDraw", "ArchSets", "FamilyConfig", "SetRange", "bct_drop_lcca_diameters",
           "draw_arch"]
