"""Authority allocation: policies that give each arm its share α of the autonomous command."""

from bicast_sim.authority.policies import (
    AuthorityContext,
    AuthorityPolicy,
    AutonomousPolicy,
    DiscretePolicy,
    FixedPolicy,
    ManualPolicy,
    load_policy,
)

__all__ = [
    "AuthorityContext",
    "AuthorityPolicy",
    "AutonomousPolicy",
    "DiscretePolicy",
    "FixedPolicy",
    "ManualPolicy",
    "load_policy",
]
