r"""Contacts: kinematic equalities on vdot and contact forces inside friction cones.

.. math:: J_c \dot v = -\dot J_c v - \gamma J_c v, \qquad F f \geq 0, \qquad
    \text{EoM: } M \dot v + N = S^T \tau + J_f^T f
"""

from controller_pkg.contacts.contact import Contact, ContactRows
from controller_pkg.contacts.foot_contact import (
    JVRC1_SOLE_CENTER,
    JVRC1_SOLE_HALF_SIZE,
    FootContact,
)

__all__ = ["JVRC1_SOLE_CENTER", "JVRC1_SOLE_HALF_SIZE", "Contact", "ContactRows", "FootContact"]
