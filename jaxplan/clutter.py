"""Random clutter: obstacle scenes for tests, benchmarks and demos that vary the way real cells do."""

from __future__ import annotations

from typing import Sequence

import numpy as np

from jaxplan.collision import in_collision
from jaxplan.robot import Robot
from jaxplan.scene import Scene, bucket


def random_box_scene(
    robot: Robot,
    rng: np.random.Generator,
    count: int,
    avoid_xy: np.ndarray,
    *,
    avoid_radius: float = 0.35,
    low: Sequence[float] = (-1.2, -1.4, 0.0),
    high: Sequence[float] = (1.2, 0.8, 1.4),
    half: tuple[float, float] = (0.04, 0.12),
    keep_clear: np.ndarray | None = None,
    clear_margin: float = 0.05,
    capacity: int | None = None,
) -> Scene:
    """``count`` random axis-aligned boxes in the robot's surroundings (tests, benchmarks, demos).

    Boxes keep ``avoid_radius`` (xy) from every point of ``avoid_xy (K, 2)`` (e.g. pick targets) and do not
    touch the configurations ``keep_clear (N, dof)`` (default: the initial one) within ``clear_margin``.
    """
    keep = np.asarray(robot.q_initial, np.float32)[None] if keep_clear is None else np.asarray(keep_clear, np.float32)
    avoid = np.asarray(avoid_xy, np.float64).reshape(-1, 2)
    boxes = []
    while len(boxes) < count:
        c = rng.uniform(low, high)
        h = rng.uniform(half[0], half[1], 3)
        if len(avoid) and np.min(np.linalg.norm(avoid - c[:2], axis=1)) < avoid_radius:
            continue
        if bool(np.any(np.asarray(in_collision(robot, Scene.build(boxes=[(c, None, h)]), keep, margin=clear_margin)))):
            continue
        boxes.append((c, None, h))
    return Scene.build(boxes=boxes, capacity={"box": capacity or bucket(count)})
