"""trilimb from Python: the muscle-driven three-link limb of Heitmann, Ferns &
Breakspear (2012), cross-checked on several physics backends.

The functions mirror the ``trilimb`` CLI's commands, on the same library code
(no subprocess), and return the records their ``--json`` output prints
(docs/json.md in the repository): dicts and lists with the same keys, with
numpy arrays where the data are arrays. Each result carries a ``stamp`` whose
``command`` is the CLI command that prints the same record.

    >>> import trilimb
    >>> sc = trilimb.scenario("fig4")
    >>> eq = trilimb.equilibria(sc, condition="balanced")
    >>> [round(e["angles_deg"][0]) for e in eq["equilibria"]]
    [76, 284, 180]

Bad input raises ``ValueError`` with the CLI's one-line message; a run that
ends early (a joint limit, a step-size underflow) is a status in the result.
The GIL is released while a command computes.
"""

from ._trilimb import (
    Scenario,
    Simulation,
    Trajectory,
    __version__,
    backends,
    basins,
    compare,
    continuation,
    equilibria,
    joint_trajectory,
    joint_view,
    limb_equilibria,
    limb_release,
    linearize,
    merge,
    options,
    scenario,
    scenarios,
    simulate,
    statics,
    statics_map,
    statics_request,
    sweep,
)

__all__ = [
    "Scenario",
    "Simulation",
    "Trajectory",
    "__version__",
    "backends",
    "basins",
    "compare",
    "continuation",
    "equilibria",
    "joint_trajectory",
    "joint_view",
    "limb_equilibria",
    "limb_release",
    "linearize",
    "merge",
    "options",
    "scenario",
    "scenarios",
    "simulate",
    "statics",
    "statics_map",
    "statics_request",
    "sweep",
]
