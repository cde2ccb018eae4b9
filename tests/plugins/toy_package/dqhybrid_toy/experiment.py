"""An experiment with one claim: the toy latch brings the lagged body to the identity.

It runs the package's own scenario file (``scenarios/toy_lag.toml``) and joins the report in a
section of its own. ``dqhybrid reproduce --only toy_lag`` runs it.
"""

from pathlib import Path

from dqhybrid.experiments.claims import claim
from dqhybrid.experiments.core import register_section
from dqhybrid.experiments.paper import Experiment, register_experiment
from dqhybrid.experiments.run import run_scenario
from dqhybrid.experiments.scenario import load_scenario

SCENARIO = Path(__file__).parent / "scenarios" / "toy_lag.toml"
#: The claim's threshold: the largest final distance ``1 - |eta|`` that counts as "at the identity".
FINAL_DISTANCE = 0.05

register_section("toy", "Beyond the paper: the toy plugin", "Components of the dqhybrid-toy package.", rank=90)


@register_experiment
class ToyLag(Experiment):
    """The toy latch on the lagged body, from the package's own scenario file."""

    name = "toy_lag"
    title = "The toy latch on the lagged body"
    section = "toy"

    def n_ticks(self, settings):
        return 1

    def run(self, settings, tick):
        r = run_scenario(load_scenario(SCENARIO))
        tick()
        eta = r.arrays["x_e"][:, 0]
        measured = {"final_distance": float(1.0 - abs(eta[-1])), "n_switches": int(r.metrics["n_switches"])}
        return self.result("ok", {"scenario": SCENARIO.name}, measured, {"t": r.arrays["t"], "eta": eta})

    def statements(self):
        return {"TOY1": f"The toy latch brings the lagged body to the identity (1 - |eta| <= {FINAL_DISTANCE:g})"}

    def judge(self, result):
        rule = [{"left": "final_distance", "op": "<=", "right": FINAL_DISTANCE}]
        return [claim("TOY1", self.name, self.statements()["TOY1"], result.measured, rule)]
