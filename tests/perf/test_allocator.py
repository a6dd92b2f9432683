"""looming.allocator keeps frame-sized buffers in the process (no fresh pages every frame)."""

import os
import subprocess
import sys

import pytest

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc mallopt")

PROBE = r"""
import numpy as np, looming.allocator as a
def rss_mb():
    return int(open('/proc/self/statm').read().split()[1]) * 4096 / 2**20
tuned = a.tune()
before = rss_mb()
for _ in range(3):  # a frame's worth of 1 MB buffers (a 640x360 float32 image is 0.9 MB)
    bufs = [np.ones(2**20, np.uint8) for _ in range(8)]
    del bufs
print(int(tuned), round(rss_mb() - before, 1))
"""


def _probe(env_value):
    env = dict(os.environ, LOOMING_MALLOC_TUNING=env_value)
    out = subprocess.run([sys.executable, "-c", PROBE], env=env, capture_output=True, text=True,
                         check=True).stdout.split()
    return int(out[0]), float(out[1])


def test_tuned_allocator_keeps_freed_frame_buffers():
    tuned, kept_mb = _probe("1")
    assert tuned == 1
    assert kept_mb > 6  # the freed 8 MB stay in the heap for the next frame


def test_untuned_allocator_returns_large_blocks_and_can_be_switched_off():
    tuned, kept_mb = _probe("0")
    assert tuned == 0
    assert kept_mb < 2  # glibc gave them back: the next frame faults in fresh pages


def test_the_library_leaves_malloc_alone_and_the_command_line_tunes_it():
    code = ("import looming.allocator as a, looming; looming.Pipeline(); lib = a._done; "
            "from looming._cli.main import main; main(['config', 'show', '--bare']); print(lib, a._done)")
    env = dict(os.environ, LOOMING_MALLOC_TUNING="1")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=True).stdout.split()
    assert out[-2:] == ["None", "True"]
