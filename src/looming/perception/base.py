"""The stage interface (after PySceneDetect's detectors): one ``process`` and an optional
``reset``. Stages keep whatever state they need between frames and drop it in ``reset`` (the first
frame, a change of frame size, or a gap in the stream)."""

from __future__ import annotations


class Stage:
    """One step of the pipeline."""

    #: the name used in ``timings_ms`` and logs.
    name: str = "stage"

    def reset(self) -> None:
        """Forget all state carried between frames."""
