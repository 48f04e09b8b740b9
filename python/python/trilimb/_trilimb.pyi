"""Type stubs of the native module (src/lib.rs). Every result dict has the
keys of the CLI command's ``--json`` record (docs/json.md) plus ``stamp``."""

from os import PathLike
from typing import Any, Dict, Iterator, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

Record = Dict[str, Any]
Angles = Union[str, Sequence[float]]
ScenarioLike = Union["Scenario", str]

class Scenario:
    """A scenario: the limb, its conditions, initial postures and numerical
    settings, from a built-in name or a TOML file (docs/scenarios.md)."""

    @staticmethod
    def from_toml(text: str, origin: str = "<string>") -> "Scenario":
        """A scenario from TOML text; ``origin`` names it in error messages."""
    def with_overrides(self, overrides: Mapping[str, float]) -> "Scenario":
        """A copy with model fields set, e.g. ``{"muscles.A.x0": 2.9}``."""
    def field(self, path: str) -> float:
        """The value of a dotted numeric field, e.g. ``"muscles.A.x0"``."""
    def backends(self) -> List[str]:
        """The variants ``compare`` runs this scenario on by default."""
    @property
    def name(self) -> str: ...
    @property
    def title(self) -> str: ...
    @property
    def origin(self) -> str: ...
    @property
    def text(self) -> str:
        """The TOML text it was built from."""
    @property
    def conditions(self) -> List[str]: ...
    @property
    def links(self) -> int: ...
    @property
    def initial_postures(self) -> int: ...
    @property
    def duration(self) -> float:
        """Simulated time per run (s)."""

class Trajectory:
    """One run's samples (SI units) and its status and cost."""

    t: npt.NDArray[np.float64]
    """Sample times (s), shape (samples,)."""
    theta: npt.NDArray[np.float64]
    """Joint angles (rad), shape (samples, joints)."""
    omega: npt.NDArray[np.float64]
    """Joint rates (rad/s), shape (samples, joints)."""
    tips: npt.NDArray[np.float64]
    """Distal tip of every link (m), shape (samples, links, 2)."""
    gaps: npt.NDArray[np.float64]
    """Joint gaps (m), shape (samples, joints); (samples, 0) for exact joints."""
    energy: npt.NDArray[np.float64]
    """Total energy (J), shape (samples,)."""
    backend: str
    condition: str
    posture: int
    status: str
    """finished, joint_limit, step_size_underflow, non_finite (the run diverged; detail names the time and variable), max_steps or error."""
    detail: str
    method: Optional[str]
    cost: Dict[str, float]
    """wall_s, rhs_evals, steps, rejected, jacobians."""
    record: Record
    """The run's entry in ``simulate --json``'s ``runs``."""
    stamp: Record

class Simulation:
    """The runs of ``simulate``, in ``simulate --json``'s order."""

    @property
    def runs(self) -> List[Trajectory]: ...
    @property
    def summary(self) -> List[Record]: ...
    @property
    def stamp(self) -> Record: ...
    def to_dict(self) -> Record:
        """``simulate --json``'s output, stamp included."""
    def __len__(self) -> int: ...
    def __getitem__(self, i: int) -> Trajectory: ...
    def __iter__(self) -> Iterator[Trajectory]: ...

def scenario(name_or_path: str) -> Scenario:
    """A built-in scenario by name, or a scenario file by path."""

def scenarios() -> List[str]:
    """The built-in scenarios' names."""

def backends() -> List[str]:
    """The backends this build has."""

# Each command's keywords are its CLI flags, declared once in the Rust
# library (trilimb-commands' options structs): `trilimb.options("basins")`
# gives them with their defaults, and a test checks these stubs against it.

def simulate(
    scenario: ScenarioLike,
    *,
    backend: str = ...,
    condition: Optional[str] = ...,
    duration: Optional[float] = ...,
    method: Optional[str] = ...,
) -> Simulation:
    """Simulate on one backend or all (``trilimb simulate``)."""

def compare(
    scenario: ScenarioLike,
    *,
    backends: Union[None, str, Sequence[str]] = ...,
    duration: Optional[float] = ...,
    tolerances: Union[None, str, "PathLike[str]"] = ...,
) -> Record:
    """Every backend variant against ``reduced`` (``trilimb compare``)."""

def equilibria(scenario: ScenarioLike, *, condition: Optional[str] = ...) -> Record:
    """Equilibria at rest with their stability (``trilimb equilibria``)."""

def continuation(scenario: ScenarioLike) -> Record:
    """Branches, folds, branch points, cusps (``trilimb continuation``)."""

def linearize(
    scenario: ScenarioLike,
    *,
    condition: Optional[str] = ...,
    at: Angles = ...,
) -> Record:
    """A = ∂f/∂x and B = ∂f/∂a (numpy) with the modes (``trilimb linearize``);
    ``hand``: the hand's stiffness K_x, its symmetric part, curl and ellipse."""

def statics(
    scenario: ScenarioLike,
    target: Angles,
    *,
    aims: Sequence[str] = ...,
    margin: Optional[float] = ...,
    compare_with: Optional[str] = ...,
) -> Record:
    """The activations that hold ``target`` (degrees), stably (``trilimb statics``);
    ``aims`` as ``--aim`` spells them, among them ``hand-stiffness=K[@ANGLE]``,
    ``hand-orientation=ANGLE[~TOL]`` and ``damping-ratio=Z``; the record's
    ``hand`` (the hand's stiffness at the answer) and ``damping_ratio_min``;
    ``compare_with="opensim"`` sets an engine's own least-effort answer beside it."""

def statics_map(
    scenario: ScenarioLike,
    *,
    fixed: Optional[Angles] = ...,
    grid: int = ...,
    margin: Optional[float] = ...,
    compare_with: Optional[str] = ...,
) -> Record:
    """Feasible, stable, unique targets over joints 1–2 (``trilimb statics-map``);
    ``compare_with="opensim"`` sets an engine's own least-effort answers beside them."""

def basins(
    scenario: ScenarioLike,
    condition: str,
    *,
    backend: str = ...,
    grid: int = ...,
    samples: int = ...,
    axes: Union[str, Tuple[int, int]] = ...,
    fixed: Optional[Angles] = ...,
    seed: int = ...,
    max_duration: Optional[float] = ...,
    rtol: float = ...,
    method: Optional[str] = ...,
    safety: float = ...,
    full_runs: bool = ...,
) -> Record:
    """Basins of attraction: a slice and Monte-Carlo shares (``trilimb basins``)."""

def sweep(
    scenario: ScenarioLike,
    params: Sequence[str],
    *,
    backend: str = ...,
    shard: Optional[str] = ...,
    method: Optional[str] = ...,
) -> Record:
    """A parameter sweep or one shard of it: the file ``trilimb sweep --out`` writes."""

def merge(files: Sequence[Union[str, PathLike[str]]]) -> Record:
    """Shard files merged: the file the unsharded ``sweep`` or ``basins --out`` writes."""

def options(command: str) -> Dict[str, Any]:
    """A command's keywords with their defaults, as its CLI flags take them."""

# The explorer's computations (`trilimb serve`, docs/serve.md): keywords are
# the endpoint's JSON body, and each returns the record the endpoint answers.

def joint_view(
    scenario: ScenarioLike,
    *,
    aA: float = ...,
    aB: float = ...,
    parameters: Dict[str, float] = ...,
    omega_max: float = ...,
) -> Record:
    """The one-joint view: equilibria, nullcline and field at ``aA``, ``aB`` (``POST …/joint``)."""

def joint_trajectory(
    scenario: ScenarioLike,
    *,
    joint: Dict[str, Any] = ...,
    theta_deg: float = ...,
    omega: float = ...,
    duration: Optional[float] = ...,
) -> Record:
    """A phase-plane trajectory from ``theta_deg``, ``omega`` (``POST …/joint/trajectory``)."""

def limb_equilibria(scenario: ScenarioLike, *, activations: Sequence[Any] = ...) -> Record:
    """The limb's equilibria at ``activations`` (``POST …/limb/equilibria``)."""

def limb_release(
    scenario: ScenarioLike,
    *,
    activations: Sequence[Any] = ...,
    theta_deg: Sequence[float] = ...,
    backends: Sequence[str] = ...,
    duration: Optional[float] = ...,
) -> Record:
    """The limb released from ``theta_deg`` at rest on each of ``backends`` (``POST …/limb/release``)."""

def statics_request(
    scenario: ScenarioLike,
    *,
    target_deg: Sequence[float],
    aims: Sequence[str] = ...,
    margin: Optional[float] = ...,
) -> Record:
    """The activations that hold ``target_deg``, stably, for ``aims`` (``POST …/statics``)."""
