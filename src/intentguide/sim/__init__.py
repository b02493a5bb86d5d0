"""The plan flown in closed loop: Monte Carlo runs in the nonlinear J2 truth with
navigation and execution errors, re-planning by the plan's own SCP, and faults.

- `settings`: `SimSettings` (re-planning, error scale, faults) and the loop's constants.
- `flown`: `flown_plan(trajectory)`, the converged plan as arrays (`FlownPlan`).
- `replan`: the re-solve from a navigation estimate, solvers cached per shape.
- `loop`: `fly_batch`, the closed loop of a batch of runs, node by node.
- `engine`: `simulate`, many runs over a local process pool or Dask.
- `summary`, `figure`, `files`: the per-run table, simulation.json and the figure.
- `request`: one simulation as a JSON request (the console's `/api/simulate`).
"""

from .engine import Simulation, run_seeds, simulate
from .files import read_runs, write_simulation
from .flown import FlownPlan, flown_plan
from .loop import RunRecord, fly_batch
from .settings import SimSettings
from .summary import SIMULATION_SCHEMA, summary

__all__ = ["SIMULATION_SCHEMA", "FlownPlan", "RunRecord", "SimSettings", "Simulation",
           "flown_plan", "fly_batch", "read_runs", "run_seeds", "simulate", "summary",
           "write_simulation"]
