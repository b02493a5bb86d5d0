"""The product's jobs, each written once for every front end (the CLI, the console's API,
the evaluations): a checked request in, a typed outcome out; the front ends only parse
inputs and format outcomes."""

from .plan import DEFAULT_MC, DEFAULT_SEARCH, PlanOutcome, PlanRequest, plan, plan_request
from .solve import SolveOutcome, SolveRequest, solve, solve_request

__all__ = ["DEFAULT_MC", "DEFAULT_SEARCH", "PlanOutcome", "PlanRequest", "SolveOutcome",
           "SolveRequest", "plan", "plan_request", "solve", "solve_request"]
