"""The intent-to-trajectory pipeline: reasoner -> waypointer -> solver, with operator
overrides at each interception point. Typed end to end: the solver stage returns the solve
with its metrics (`metrics.trajectory.MeasuredSolution`), verification is a
`scp.verify.VerifyReport`; the front ends make JSON where they write a file or an answer.

- `stages`: the stage protocols, the heuristic stages, the SCP stage, the decision
  stage's case evaluator of them (`StageEvaluator`) and the registries.
- `overrides`: operator plans (`--behaviors`, `--plan`) and waypoints, checked.
- `run`: `run_pipeline`, the main job, through the decision stage (the `decision`
  package: propose K plans, evaluate them, choose the strict best, explain it with
  checkable claims). `record`: its run.json.
- `html`: a self-contained interactive HTML view of a trajectory.
"""

from .overrides import parse_behaviors, plan_from_behaviors
from .run import PipelineResult, parse_intent, prepare, run_pipeline, verify_measured
from .stages import (
    REASONERS,
    WAYPOINTERS,
    HeuristicReasoner,
    HeuristicWaypointer,
    Reasoner,
    SCPStageSolver,
    Solver,
    StageEvaluator,
    Waypointer,
    make_reasoner,
    make_waypointer,
)

__all__ = [
    "REASONERS", "WAYPOINTERS", "HeuristicReasoner", "HeuristicWaypointer", "PipelineResult",
    "Reasoner", "SCPStageSolver", "Solver", "StageEvaluator", "Waypointer", "make_reasoner",
    "make_waypointer",
    "parse_behaviors", "parse_intent", "plan_from_behaviors", "prepare", "run_pipeline",
    "verify_measured",
]
