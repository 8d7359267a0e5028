"""The pick-and-place picture a participant sees: the simulator's own scene, rendered offscreen by MuJoCo.

The picture is committed (``srs_torchrl/collect/static/pickplace-scene.png``, served as
``/static/pickplace-scene.png``), so the server needs no MuJoCo. This command remakes it from
gymnasium-robotics' ``FetchPickAndPlace-v4`` model, the env the trainer uses (the ``pickplace``
extra; offscreen OpenGL through EGL, which Mesa provides without a display)::

    MUJOCO_GL=egl python -m srs_torchrl.collect.scene

The task drawn is the env's own ``reset(seed=SEED)``: the block on the table and the target
(the red ball) in the air, the case the paper's question is about.
"""
from __future__ import annotations

import argparse
import contextlib
import io
import os
from collections.abc import Sequence
from pathlib import Path

__all__ = ["CAMERA", "PICTURE", "SEED", "render_scene"]

#: Where the committed picture lives (package data).
PICTURE = Path(__file__).parent / "static" / "pickplace-scene.png"

#: The env's reset seed of the picture: a target in the air, in view, away from the gripper.
SEED = 4

#: MuJoCo's free camera: in front of the robot, looking at the table.
CAMERA = {"distance": 1.4, "azimuth": 210.0, "elevation": -20.0, "lookat": [1.25, 0.8, 0.6]}


def render_scene(out: str | os.PathLike = PICTURE, width: int = 640, height: int = 400, seed: int = SEED) -> Path:
    """Renders the pick-and-place scene to a PNG file; returns its path.

    Examples:
        >>> import tempfile  # doctest: +SKIP
        >>> render_scene(Path(tempfile.mkdtemp()) / "scene.png").read_bytes()[:4]  # doctest: +SKIP
        b'\\x89PNG'
    """
    os.environ.setdefault("MUJOCO_GL", "egl")  # offscreen, without a display
    import gymnasium as gym
    from PIL import Image

    with contextlib.redirect_stderr(io.StringIO()):  # gymnasium-robotics' notice about Adroit
        import gymnasium_robotics
    gym.register_envs(gymnasium_robotics)
    env = gym.make("FetchPickAndPlace-v4", render_mode="rgb_array", width=width, height=height,
                   default_camera_config=CAMERA)
    try:
        env.reset(seed=seed)
        pixels = env.render()
    finally:
        env.close()
    out = Path(out)
    Image.fromarray(pixels).save(out, optimize=True)
    return out


def main(argv: Sequence[str] | None = None) -> Path:
    """``python -m srs_torchrl.collect.scene [--out FILE]``."""
    p = argparse.ArgumentParser(prog="python -m srs_torchrl.collect.scene", description=__doc__.split("\n")[0])
    p.add_argument("--out", default=str(PICTURE), help=f"the PNG to write (default {PICTURE})")
    a = p.parse_args(argv)
    path = render_scene(a.out)
    print(path)
    return path


if __name__ == "__main__":
    main()
