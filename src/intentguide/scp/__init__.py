"""Sequential convex programming for the minimum-fuel, passively safe transfer (paper eq. 1).

- `problem`, `cvxpy_problem`: the convex subproblem (direct sparse Clarabel; cvxpy
  baselines). `solver`: the SCP loop and its settings.
- `api`: from Scenario / Waypoints / Plan to a solve; `solve` returns the typed in-memory
  `Solution` (JSON is made above, in `metrics.trajectory`).
- `verify`: independent checks of a solution (`verify_solution`) or of a trajectory file
  (`verify_trajectory`). `certify`: its passive-safety report (`solution_safety`,
  `trajectory_safety`). `burns`: the burn plan that is executed (the impulses below the
  minimum impulse removed, the kept burns retargeted, re-propagated and re-verified).
"""
