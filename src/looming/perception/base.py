"""The stage contract (after PySceneDetect's detectors).

A stage is one step of the per-frame flow. It has

* ``name``: its key in ``FrameResult.timings_ms``, in logs and in :attr:`FrameState.results`;
* ``section``: the config table it reads (``Config.<section>``); when that table has an
  ``enabled`` field, that field is the stage's switch;
* ``process(frame)``: one call per frame, returning the stage's own typed result (a frozen
  dataclass defined next to the stage), which the pipeline stores under ``name`` for the stages
  after it;
* optional hooks: ``off(frame)``, what the stage passes on when it is switched off (a stage
  without a switch need not define it); ``reset()``, forget the state carried between frames (the
  first frame, a change of frame size, time going backwards); ``from_config(config)``, how to build
  it from the whole configuration when it reads more than its own table.

Per-stage constants live on the class, documented. A new stage is one file (its class and its
result) plus one config table, and one entry in :data:`looming.perception.pipeline.STAGE_TYPES`.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar, Generic, TypeVar

import numpy as np

from looming.errors import ConfigError

if TYPE_CHECKING:
    from looming.config import Config
    from looming.types import Attitude

R = TypeVar("R")
T = TypeVar("T")


@dataclass
class FrameState:
    """What the stages of one frame share: the frame, and each stage's result as it comes.

    Attributes:
        grey: ``(H, W) uint8`` the frame in grey levels.
        t_s: the frame's time, s.
        dt_s: time since the previous frame, s; 0 on the first frame after a reset.
        previous: the previous frame's state (its ``previous`` dropped), or ``None`` after a reset.
        results: each stage's result by stage name, in stage order.
        next_points: ``(K, 2) float32`` the points this frame hands to the next frame's tracking,
            px (set by the stages that find them).
        next_ids: ``(K,) int64`` their track ids.
        attitude: the vehicle's attitude when the frame was taken, ``None`` when the source
            does not know it (a video, a bag without it).
    """

    grey: np.ndarray
    t_s: float
    dt_s: float
    previous: FrameState | None = None
    results: dict[str, Any] = field(default_factory=dict)
    next_points: np.ndarray = field(default_factory=lambda: np.empty((0, 2), np.float32))
    next_ids: np.ndarray = field(default_factory=lambda: np.empty(0, np.int64))
    attitude: Attitude | None = None

    @property
    def width_px(self) -> int:
        return int(self.grey.shape[1])

    def get(self, name: str, kind: type[T]) -> T:
        """The result of stage ``name``, checked to be a ``kind``."""
        try:
            value = self.results[name]
        except KeyError:
            raise ConfigError(
                f"a stage needs the result of stage '{name}', which has not run before it "
                f"(stages so far: {', '.join(self.results) or 'none'})"
            ) from None
        if not isinstance(value, kind):
            raise TypeError(f"stage '{name}' gave a {type(value).__name__}, not a {kind.__name__}")
        return value


class Stage(abc.ABC, Generic[R]):
    """One step of the pipeline (see the module doc for the contract)."""

    #: the name used in ``timings_ms``, logs and :attr:`FrameState.results`.
    name: ClassVar[str] = "stage"
    #: the config table the stage reads; its ``enabled`` field, if any, is the stage's switch.
    section: ClassVar[str] = ""

    @classmethod
    def from_config(cls, config: Config) -> Stage[R]:
        """The stage built from the whole configuration (default: from its own table)."""
        return cls(getattr(config, cls.section or cls.name))  # type: ignore[call-arg]

    @classmethod
    def enabled(cls, config: Config) -> bool:
        """The stage's switch: its table's ``enabled`` field, or always on."""
        return bool(getattr(getattr(config, cls.section or cls.name), "enabled", True))

    @abc.abstractmethod
    def process(self, frame: FrameState) -> R:
        """This stage's result for ``frame``."""

    def off(self, frame: FrameState) -> R:
        """What the stage passes on when it is switched off."""
        raise ConfigError(f"the {self.name} stage cannot be switched off")

    def reset(self) -> None:  # noqa: B027 - optional hook
        """Forget all state carried between frames."""
