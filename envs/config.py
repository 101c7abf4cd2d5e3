"""The options of a drone-team environment as one frozen, validated value.

>>> cfg = EnvConfig(control_hz=48, physics_hz=240)
>>> cfg.substeps, round(cfg.control_dt, 4)
(5, 0.0208)
>>> EnvConfig(vmax=0)
Traceback (most recent call last):
    ...
planner.core.errors.InputError: vmax: must be positive, got 0
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from planner.core.errors import InputError

DEFAULT_SCENE = "wildlife_count.toml"
REWARDS = ("sparse", "automaton")
ACTION_TYPES = ("velocity", "waypoint", "rpm")
RENDER_MODES = (None, "human", "rgb_array")
CAMERAS = ("overview", "chase")
DYNAMICS = ("pybullet", "kinematic")


@dataclass(frozen=True, slots=True, kw_only=True)
class EnvConfig:
    """Every option of :class:`envs.parallel.ParkRangersParallelEnv` (see its "Arguments").

    Attributes:
        action_type: ``velocity``, ``waypoint`` or ``rpm``.
        control_hz: control (and monitor) rate in Hz.
        physics_hz: physics rate in Hz, a multiple of ``control_hz``.
        max_steps: control steps before every agent is truncated.
        monitor_rays: sampled rays per ``visible(x, R)`` evaluation.
        terminate_on_verdict: end the episode once the verdict is permanent.
        wind: std of the seeded gust acceleration in m/s^2 (0 = calm).
        start_noise: uniform start jitter per coordinate in m.
        vmax: speed limit of the velocity and waypoint actions in m/s.
        render_mode: None, ``human`` or ``rgb_array``.
        render_size: (width, height) of ``rgb_array`` frames in pixels.
        camera: ``overview`` or ``chase``.
        seed: seed of the first reset that is given none.
        reward: ``sparse`` (the formula's verdict) or ``automaton`` (plus potential-based
            shaping from the formula's automaton; :mod:`envs.rewards`).
        shaping_gamma: discount of the shaping term, in (0, 1].
        collision_penalty: subtracted from the reward of a colliding agent (>= 0).
        observe_automaton: append the automaton state one-hot and the accepting flag.
        observe_regions: append each spec region's centre relative to the drone.
        normalize_actions: actions in [-1, 1] (:func:`envs.spaces.to_command`).
        dynamics: ``pybullet`` (rigid bodies, rotor forces, the cascaded PID) or
            ``kinematic`` (the point-mass model of :mod:`envs.kinematic`, no physics engine
            step; velocity and waypoint actions only).

    Raises:
        InputError: an option is out of range, naming it (``field``) and the value.
    """

    action_type: str = "velocity"
    control_hz: int = 48
    physics_hz: int = 240
    max_steps: int = 2400
    monitor_rays: int = 64
    terminate_on_verdict: bool = False
    wind: float = 0.0
    start_noise: float = 0.0
    vmax: float = 2.0
    render_mode: str | None = None
    render_size: tuple[int, int] = (320, 240)
    camera: str = "overview"
    seed: int | None = None
    reward: str = "sparse"
    shaping_gamma: float = 1.0
    collision_penalty: float = 0.0
    observe_automaton: bool = False
    observe_regions: bool = False
    normalize_actions: bool = False
    dynamics: str = "pybullet"

    def __post_init__(self) -> None:
        if self.action_type not in ACTION_TYPES:
            _bad("action_type", f"must be one of {ACTION_TYPES}, got {self.action_type!r}")
        control, physics = int(self.control_hz), int(self.physics_hz)
        if control <= 0 or physics <= 0 or physics % control:
            _bad(
                "control_hz",
                f"physics_hz ({self.physics_hz}) must be a positive multiple of control_hz "
                f"({self.control_hz})",
            )
        if int(self.max_steps) <= 0:
            _bad("max_steps", f"must be positive, got {self.max_steps}")
        for name in ("wind", "start_noise"):
            v = getattr(self, name)
            if not math.isfinite(v) or v < 0:
                _bad(name, f"must be a finite number >= 0, got {v}")
        if not math.isfinite(self.vmax) or self.vmax <= 0:
            _bad("vmax", f"must be positive, got {self.vmax}")
        if self.render_mode not in RENDER_MODES:
            _bad("render_mode", f"must be None, 'human' or 'rgb_array', got {self.render_mode!r}")
        if self.reward not in REWARDS:
            _bad("reward", f"must be one of {REWARDS}, got {self.reward!r}")
        if not (math.isfinite(self.shaping_gamma) and 0.0 < self.shaping_gamma <= 1.0):
            _bad("shaping_gamma", f"must be in (0, 1], got {self.shaping_gamma}")
        if not math.isfinite(self.collision_penalty) or self.collision_penalty < 0:
            _bad("collision_penalty", f"must be a finite number >= 0, got {self.collision_penalty}")
        if self.dynamics not in DYNAMICS:
            _bad("dynamics", f"must be one of {DYNAMICS}, got {self.dynamics!r}")
        if self.dynamics == "kinematic" and self.action_type == "rpm":
            _bad("dynamics", "'kinematic' takes velocity or waypoint actions, not rpm")
        if self.camera not in CAMERAS:
            _bad("camera", f"must be 'overview' or 'chase', got {self.camera!r}")
        for name, value in (
            ("control_hz", control),
            ("physics_hz", physics),
            ("max_steps", int(self.max_steps)),
            ("terminate_on_verdict", bool(self.terminate_on_verdict)),
            ("wind", float(self.wind)),
            ("start_noise", float(self.start_noise)),
            ("vmax", float(self.vmax)),
            ("shaping_gamma", float(self.shaping_gamma)),
            ("collision_penalty", float(self.collision_penalty)),
            ("observe_automaton", bool(self.observe_automaton)),
            ("observe_regions", bool(self.observe_regions)),
            ("normalize_actions", bool(self.normalize_actions)),
        ):
            object.__setattr__(self, name, value)

    @property
    def control_dt(self) -> float:
        """Control period in s."""
        return 1.0 / self.control_hz

    @property
    def substeps(self) -> int:
        """Physics steps per control step."""
        return self.physics_hz // self.control_hz


def _bad(field: str, what: str) -> None:
    raise InputError(what, field=field)


def default_scene_path() -> Path | None:
    """The shipped wildlife scene (package data of ``scenes``, installed with the package; else
    ``scenes/wildlife_count.toml`` in the current directory), if any; looked up at call time.
    """
    from scenes import shipped

    if shipped(DEFAULT_SCENE).is_file():
        return shipped(DEFAULT_SCENE)
    for base in (Path.cwd() / "scenes",):
        candidate = base / DEFAULT_SCENE
        if candidate.is_file():
            return candidate
    return None


def require_default_scene() -> Path:
    """``default_scene_path()``, or an InputError when the shipped scene is not there."""
    scene = default_scene_path()
    if scene is None:
        raise InputError(
            f"no scene given and the default scenes/{DEFAULT_SCENE} was not found", field="scene"
        )
    return scene
