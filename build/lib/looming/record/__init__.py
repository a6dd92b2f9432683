"""See what the drone sees, live and afterwards: Foxglove (MCAP file, live WebSocket server) and
Rerun recordings of every frame, and the offline HTML report of an output folder.

The flight loop hands each frame to :class:`~looming.record.worker.Background` as a
:class:`~looming.record.frame.FrameRecord`; the recorders run on its thread, never on the
loop's, and drop the oldest waiting frame when they fall behind (:mod:`looming.record.worker`).
The SDKs are extras (``pip install 'looming[foxglove]'``, ``'looming[rerun]'``), imported only
when asked for.

>>> opts = RecordOptions(mcap="out/run.mcap")                      # doctest: +SKIP
>>> with opts.open(lossless=True) as rec:                          # doctest: +SKIP
...     rec.submit(FrameRecord(image, result, risk=0.1))
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path

from looming.record.frame import FrameRecord, Pose, Recorder, Scene, SceneObject
from looming.record.worker import Background


@dataclass(frozen=True)
class RecordOptions:
    """What to record or show (the ``--record``, ``--foxglove``, ``--rerun`` options).

    Attributes:
        mcap: an ``.mcap`` file with Foxglove's schemas (``--record``).
        foxglove: serve the channels live over Foxglove's WebSocket protocol (``--foxglove``).
        foxglove_host: the address the server binds (``--foxglove-host``; 127.0.0.1: only
            this computer can connect).
        foxglove_port: its port (``--foxglove-port``).
        rerun: spawn a Rerun viewer and stream to it (``--rerun``).
        rerun_save: an ``.rrd`` file (``--rerun-save``).
    """

    mcap: str | Path | None = None
    foxglove: bool = False
    foxglove_host: str = "127.0.0.1"
    foxglove_port: int = 8765
    rerun: bool = False
    rerun_save: str | Path | None = None
    #: written into the MCAP file (``looming`` metadata record): what made the recording.
    metadata: tuple[tuple[str, str], ...] = ()

    @property
    def any(self) -> bool:
        return bool(self.mcap or self.foxglove or self.rerun or self.rerun_save)

    def recorders(self) -> list[Recorder]:
        """Open the recorders (files created, server started); nothing when nothing is asked."""
        out: list[Recorder] = []
        try:
            if self.mcap or self.foxglove:
                from looming.record.foxglove import FoxgloveRecorder

                out.append(FoxgloveRecorder(self.mcap, serve=self.foxglove,
                                            host=self.foxglove_host, port=self.foxglove_port,
                                            metadata=dict(self.metadata)))
            if self.rerun or self.rerun_save:
                from looming.record.rerun import RerunRecorder

                out.append(RerunRecorder(self.rerun_save, spawn=self.rerun))
        except BaseException:
            for rec in out:
                rec.close()
            raise
        return out

    def with_metadata(self, **items: str) -> RecordOptions:
        """These options with more metadata for the file."""
        return replace(self, metadata=self.metadata + tuple(items.items()))

    def open(self, lossless: bool = False) -> Background | None:
        """The recorders on their own thread, or ``None`` when nothing is asked."""
        if not self.any:
            return None
        return Background(self.recorders(), lossless=lossless)


__all__ = ["Background", "FrameRecord", "Pose", "RecordOptions", "Recorder", "Scene",
           "SceneObject"]
