"""Behaviour primitives as edges of the domain graph (paper supplement, Table 2).

Behaviour names and ids are those of `vocab.BEHAVIOR_IDS`. Station keeping (1) is a
self-loop at every domain a-e.
"""

from __future__ import annotations

from ..errors import InputError
from ..vocab import BEHAVIORS, DOMAINS

BEHAVIOR_EDGES: dict[str, tuple[tuple[str, str], ...]] = {
    "station_keeping": tuple((d, d) for d in DOMAINS),                 # (1)
    "drift_plus_v": (("d", "a"), ("a", "b"), ("d", "b")),              # (2)
    "drift_minus_v": (("b", "a"), ("a", "d"), ("b", "d")),             # (3)
    "expand_rn": (("e", "d"), ("c", "b")),                             # (4)
    "shrink_rn": (("b", "c"), ("d", "e")),                             # (5)
    "approach_from_minus_vbar": (("e", "a"),),                         # (6)
    "retreat_to_plus_vbar": (("a", "c"),),                             # (7)
    "approach_from_plus_vbar": (("c", "a"),),                          # (8)
    "retreat_to_minus_vbar": (("a", "e"),),                            # (9)
    "ducking_plus_v": (("e", "c"),),                                   # (10)
    "ducking_minus_v": (("c", "e"),),                                  # (11)
}
assert tuple(BEHAVIOR_EDGES) == BEHAVIORS


def edge_behaviors(src: str, dst: str) -> list[str]:
    """Behaviours (in Table 2 order) whose edge goes from domain src to domain dst."""
    return [b for b, edges in BEHAVIOR_EDGES.items() if (src, dst) in edges]


def out_edges(src: str) -> list[tuple[str, str]]:
    """(behaviour, target domain) pairs leaving domain src, in Table 2 order."""
    return [(b, d) for b, edges in BEHAVIOR_EDGES.items() for s, d in edges if s == src]


def target_domain(behavior: str, src: str) -> str:
    """Domain reached by `behavior` from domain `src`; InputError if that is not an edge."""
    if behavior not in BEHAVIOR_EDGES:
        raise InputError("behavior", f"unknown behaviour {behavior!r} "
                         f"(expected one of {', '.join(BEHAVIORS)})")
    for s, d in BEHAVIOR_EDGES[behavior]:
        if s == src:
            return d
    starts = ", ".join(sorted({s for s, _ in BEHAVIOR_EDGES[behavior]}))
    raise InputError("behavior", f"{behavior!r} is not an edge of Table 2 from domain "
                     f"{src!r} (it starts only from: {starts})")
