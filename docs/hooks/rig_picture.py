"""The README's and the site's picture of the rig: one frame of pendulab's own MuJoCo video.

``make rig-picture`` runs this: it renders ``SECONDS`` of ``SCENARIO`` with ``pendulab render``
(off-screen, ``MUJOCO_GL=egl`` without a display) and writes the last frame as
``docs/images/rig.png``.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

import imageio.v3 as iio
from PIL import Image

ROOT = Path(__file__).resolve().parents[2]
PICTURE = ROOT / "docs" / "images" / "rig.png"
SCENARIO = "engine_agreement"
#: simulated time (s) of the frame: the pendulums swung out, M moving in its coils
SECONDS = 1.0
#: frame size (px): small in the repository, readable on the README's first screen
SIZE = "640x480"


def draw(path: Path = PICTURE) -> Path:
    """Render the video into a scratch folder and keep its last frame at ``path``."""
    with tempfile.TemporaryDirectory() as scratch:
        video = Path(scratch) / "rig.mp4"
        subprocess.run([sys.executable, "-m", "pendulab.cli", "--no-progress", "render",
                        SCENARIO, "-o", str(video), "--seconds", str(SECONDS),
                        "--size", SIZE], check=True)
        # the ffmpeg reader cannot seek to the end: read through, keep the last
        *_, frame = iio.imiter(video)
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(frame).save(path, optimize=True)
    print(f"wrote: {path}")
    return path


if __name__ == "__main__":
    draw()
