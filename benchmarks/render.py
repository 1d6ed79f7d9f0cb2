"""How long a headless 320x240 frame of the default camera takes (median of 30, after a
warm-up), and the frame itself as a PNG to look at.

    MUJOCO_GL=egl python -m benchmarks.render [--png frame.png]

The README's picture of the scene is this frame, larger, from the task's start:

    MUJOCO_GL=egl python -m benchmarks.render --png docs/scene.png --size 960 540 --camera tank_view
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

os.environ.setdefault("MUJOCO_GL", "egl")  # before MuJoCo is imported: no display here


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--png", default=None, help="write the frame to this PNG")
    parser.add_argument("--size", type=int, nargs=2, default=(320, 240), metavar=("WIDTH", "HEIGHT"),
                        help="frame size [px] (default 320 240; at most 1280 720, the model's offscreen buffer)")
    parser.add_argument("--camera", default="tank_view", help="camera name (default tank_view)")
    parser.add_argument("--task", default="tank_cleaning", help="the task whose start is drawn (fish and wall patch placed)")
    args = parser.parse_args()
    width, height = args.size
    from bravo_sim.tasks import suite

    env = suite.load("bravo", args.task, task_kwargs={"random": 0})
    env.reset()
    camera = env.physics.model.name2id(args.camera, "camera")
    env.physics.render(height, width, camera_id=camera)  # the first frame builds the context
    times, cpu = [], []
    for _ in range(30):
        wall, process = time.perf_counter(), time.process_time()
        frame = env.physics.render(height, width, camera_id=camera)
        times.append(time.perf_counter() - wall)
        cpu.append(time.process_time() - process)
    print(f"{width}x{height} frame, camera {camera} ({args.camera}): median {1e3 * statistics.median(times):.1f} ms wall, "
          f"{1e3 * statistics.median(cpu):.1f} ms CPU; mean pixel {frame.mean():.0f}/255")
    if args.png:
        from PIL import Image

        Image.fromarray(frame).save(args.png)
        print(f"frame written to {args.png}")


if __name__ == "__main__":
    main()
