"""hand_ocp: human-hand neuromusculoskeletal estimation on Pinocchio and CasADi.

The five models of the thesis, in data-flow order: skeletal kinematics, skeletal
dynamics (:mod:`hand_ocp.skeletal_dynamics`), musculotendon kinematics, musculotendon
dynamics, activation estimation. Users start from :class:`Hand`.
"""

from hand_ocp.hand import Hand

__all__ = ["Hand", "__version__"]
__version__ = "0.1.0"
