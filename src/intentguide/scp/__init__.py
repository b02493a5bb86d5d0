"""Sequential convex programming for the minimum-fuel, passively safe transfer (paper eq. 1).

- `problem`, `cvxpy_problem`: the convex subproblem (direct sparse Clarabel; cvxpy
  baselines). `solver`: the SCP loop and its settings.
- `api`: from Scenario / Waypoints / Plan to a solve; `solve` returns the typed in-memory
  `Solution`.
- `trajectory`: the one trajectory type (`Trajectory`: `from_json` / `to_json`, made from a
  `Solution` or from arrays), what every consumer above the solver takes.
- `verify`: independent checks of a trajectory (`verify`). `certify`: its passive-safety
  report (`trajectory_safety`, a `safety.report.SafetyReport`). `burns`: the burn plan
  that is executed (the impulses below the minimum impulse removed, the kept burns
  retargeted, re-propagated and re-verified).
"""
