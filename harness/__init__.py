"""JSBSim-backed evaluation harness for fixed-wing UAV encirclement policies.

Entry points: :func:`make_env` (PettingZoo ParallelEnv), :class:`VecWorld` (batched world),
:func:`load_scenario`, and the ``harness`` command line.
"""

from harness.world.env import EncirclementEnv, make_env
from harness.world.rules import VecWorld
from harness.world.scenario import Scenario, ScenarioError, WorldParams, load_scenario, resolve_params

__version__ = "0.1.0"
__all__ = ["EncirclementEnv", "Scenario", "ScenarioError", "VecWorld", "WorldParams", "load_scenario",
           "make_env", "resolve_params", "__version__"]
