"""A campaign: drawn scenarios, each run with every formulation in lockstep, then scored."""

import json
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import yaml

from controller_pkg.analysis.metrics import json_ready
from controller_pkg.campaign.claims_table import claims_markdown, claims_text
from controller_pkg.campaign.generate import CAMPAIGN_FORMULATIONS, GeneratedScenario, generate
from controller_pkg.campaign.lockstep_run import run_lockstep
from controller_pkg.campaign.run_score import RunScore, score_run
from controller_pkg.scenario import parse_scenario


@dataclass(frozen=True)
class Campaign:
    """What a campaign ran and measured.

    Attributes:
        seed: the draw's seed.
        scenarios: the drawn scenarios.
        scores: one per scenario x formulation, in run order.
        wall_time: wall-clock duration in [s].
    """

    seed: int
    scenarios: tuple[GeneratedScenario, ...]
    scores: tuple[RunScore, ...]
    wall_time: float

    def text(self) -> str:
        """The claims tables and checks (:mod:`.claims_table`)."""
        return claims_text(self.scores)

    def write(self, out: Path) -> dict[str, Path]:
        """Write ``scores.json``, ``claims.md`` and ``scenarios/<name>.yaml`` into ``out``."""
        out = Path(out)
        (out / "scenarios").mkdir(parents=True, exist_ok=True)
        for g in self.scenarios:
            (out / "scenarios" / f"{g.name}.yaml").write_text(
                yaml.safe_dump(g.raw, sort_keys=False))
        scores = out / "scores.json"
        scores.write_text(json.dumps({
            "seed": self.seed, "wall_time": self.wall_time,
            "scenarios": [{"name": g.name, "class": g.scenario_class,
                           "compatible": g.compatible, "noise_level": g.noise_level}
                          for g in self.scenarios],
            "runs": [json_ready(asdict(s)) for s in self.scores]}, indent=2) + "\n")
        claims = out / "claims.md"
        claims.write_text(f"Campaign seed {self.seed}, {len(self.scenarios)} scenarios, from "
                          "the simulator's ground truth (controller_pkg.campaign).\n\n"
                          + claims_markdown(self.scores))
        return {"scores": scores, "claims": claims, "scenarios": out / "scenarios"}


def run_campaign(n: int, seed: int, duration: float = 4.0,
                 formulations: Sequence[str] = CAMPAIGN_FORMULATIONS,
                 classes: tuple[str, ...] | None = None,
                 progress: Callable[[str], None] | None = None,
                 activation: str | None = None) -> Campaign:
    """Draw ``n`` scenarios (:func:`generate`) and run each with every formulation.

    Args:
        n: scenarios, >= 1.
        seed: the draw's seed (the same seed gives the same scenarios and runs).
        duration: each scenario's duration in [s].
        formulations: the formulations each scenario is run with.
        classes: the scenario classes (default all).
        progress: called with a line after each run.
        activation: the adaptive-gains activation rule of every adaptive_gains formulation in
            the scenarios ("auto", the geometry's and the default, "margin", the paper's, or
            "binding"; see :class:`~controller_pkg.formulations.adaptive_gains.AdaptiveGains`);
            None: as drawn (auto).

    Raises:
        ConfigurationError: bad arguments or a scenario that does not build.
    """
    t0 = time.perf_counter()
    drawn = generate(n, seed, duration, classes)
    scores = []
    for i, g in enumerate(drawn):
        raw = g.raw if activation is None else _with_activation(g.raw, activation)
        for f in formulations:
            score = score_run(run_lockstep(parse_scenario(raw, f)), g.scenario_class,
                              g.compatible)
            scores.append(score)
            if progress:
                progress(f"[{i + 1}/{len(drawn)}] {g.name} {f}: fell {score.fell}, QP failures "
                         f"{score.qp_failures}, {score.wall_time:.1f} s")
    return Campaign(seed, tuple(drawn), tuple(scores), time.perf_counter() - t0)


def _with_activation(tree, activation: str):
    """A copy of a scenario tree whose adaptive_gains formulations use ``activation``."""
    if isinstance(tree, dict):
        out = {k: _with_activation(v, activation) for k, v in tree.items()}
        if out.get("type") == "adaptive_gains":
            out["activation"] = activation
        return out
    if isinstance(tree, list):
        return [_with_activation(v, activation) for v in tree]
    return tree
