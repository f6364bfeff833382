r"""Campaigns: random scenarios from hard classes, every formulation, claims from ground truth.

A campaign draws N scenarios (:func:`generate`, seeded: a seed reproduces them), runs each with
every formulation in lockstep in this process (:func:`run_lockstep`: the controller library's
``Controller`` and sim_bridge's ``Simulator``, the code path of the nodes without DDS), scores
each run from the true state only (:func:`score_run`) and tabulates the claims
(:func:`claims_table`), for formulation f and scenario s:

.. math:: \text{ratio}_f = \operatorname{median}_s \frac{\text{figure}_{adaptive}(s)}
    {\text{figure}_f(s)}

Importing this package asks for ProxSuite's reproducible build (``QP_REPRODUCIBLE``, see
:mod:`controller_pkg.qp.proxsuite_build`) unless the environment says otherwise, so that a seed
reproduces a campaign in any process; it takes effect only if proxsuite is not loaded yet.
"""

import os

os.environ.setdefault("QP_REPRODUCIBLE", "1")  # before the imports below load proxsuite

from controller_pkg.campaign.campaign import Campaign, run_campaign
from controller_pkg.campaign.claims_table import (
    Claim,
    claim_checks,
    claims_table,
    class_table,
    ratio_median,
)
from controller_pkg.campaign.generate import (
    CAMPAIGN_FORMULATIONS,
    SCENARIO_CLASSES,
    GeneratedScenario,
    generate,
)
from controller_pkg.campaign.lockstep_run import LockstepRun, run_lockstep
from controller_pkg.campaign.run_score import RunScore, base_motion, score_run

__all__ = [
    "CAMPAIGN_FORMULATIONS",
    "SCENARIO_CLASSES",
    "Campaign",
    "Claim",
    "GeneratedScenario",
    "LockstepRun",
    "RunScore",
    "base_motion",
    "claim_checks",
    "claims_table",
    "class_table",
    "generate",
    "ratio_median",
    "run_campaign",
    "run_lockstep",
    "score_run",
]
