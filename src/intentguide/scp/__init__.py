"""Sequential convex programming for the minimum-fuel, passively safe transfer (paper eq. 1)."""
