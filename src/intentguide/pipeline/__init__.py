"""The intent-to-trajectory pipeline: reasoner -> waypointer -> solver, with operator
overrides at each interception point. Typed end to end: the solver stage returns the solve
with its metrics (`metrics.trajectory.MeasuredSolution`), verification is a
`scp.verify.VerifyReport`; the front ends make JSON where they write a file or an answer.

- `stages`: the stage protocols, the heuristic stages, the SCP stage and the registries.
- `overrides`: operator plans (`--behaviors`, `--plan`) and waypoints, checked.
- `run`: `run_pipeline`, the main job. `record`: its run.json.
- `decision`: propose K plans, evaluate them, choose the strict best (`selection`), explain
  it with checkable claims (`explain`).
- `html`: a self-contained interactive HTML view of a trajectory.
"""

from .decision import Decision, DecisionEngine, StageEvaluator, decide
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
    Waypointer,
    make_reasoner,
    make_waypointer,
)

__all__ = [
    "Decision", "DecisionEngine", "StageEvaluator", "decide",
    "REASONERS", "WAYPOINTERS", "HeuristicReasoner", "HeuristicWaypointer", "PipelineResult",
    "Reasoner", "SCPStageSolver", "Solver", "Waypointer", "make_reasoner", "make_waypointer",
    "parse_behaviors", "parse_intent", "plan_from_behaviors", "prepare", "run_pipeline",
    "verify_measured",
]
