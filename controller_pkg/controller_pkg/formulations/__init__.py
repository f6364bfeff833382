r"""Formulations: how a geometry's rows become QP rows on the accelerations vdot.

A formulation turns the rows of any geometry (``controller_pkg.constraints``) into

.. math:: J \dot v \geq \text{lower}, \quad \text{lower} = -K_v \dot h - K_p h - \text{drift}

for POSITION rows (a 2nd-order ODI, eqs. 19, 21, 22; inactive rows have lower = -inf; Del
Prete's viability bounds give ``lower`` directly) and
:math:`\text{lower} = -\gamma h - \text{drift}` for VELOCITY rows (eq. 23). Formulations are
stateful (gains latched at activation): one instance per constraint, ``reset()`` after a hold.

``FORMULATIONS`` maps a config's formulation type to its class; each has ``from_config(cfg)``.
"""

from controller_pkg.formulations.adaptive_gains import (
    AdaptiveGains,
    activation_gains,
    entry_gains,
)
from controller_pkg.formulations.formulation import Formulation, FormulationRows, velocity_rows
from controller_pkg.formulations.velocity_damper import VelocityDamper
from controller_pkg.formulations.viability import Viability
from controller_pkg.formulations.viability_delprete import ViabilityDelPrete, delprete_lower_bound

#: Formulation classes by config type.
FORMULATIONS: dict[str, type[Formulation]] = {
    "adaptive_gains": AdaptiveGains,
    "velocity_damper": VelocityDamper,
    "viability": Viability,
    "viability_delprete": ViabilityDelPrete,
}

__all__ = [
    "FORMULATIONS",
    "AdaptiveGains",
    "Formulation",
    "FormulationRows",
    "VelocityDamper",
    "Viability",
    "ViabilityDelPrete",
    "activation_gains",
    "delprete_lower_bound",
    "entry_gains",
    "velocity_rows",
]
