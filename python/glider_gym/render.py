"""Drawing an episode (depth vs target, pitch, U1, U2 over time) for `render()`."""

from __future__ import annotations

from typing import Any

import numpy as np


def draw_episode(
    history: dict[str, list[float]], figure: Any = None, human: bool = False
) -> tuple[Any, np.ndarray]:
    import matplotlib

    if not human:
        matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    if figure is None:
        figure, _ = plt.subplots(4, 1, figsize=(6, 6), sharex=True)
    axes = figure.axes
    t = history.get("t", [])
    panels = [
        (("depth", "depth"), ("target", "target")),
        (("pitch", "pitch θ (rad)"),),
        (("u1", "U1 (kg)"),),
        (("u2", "U2 (m)"),),
    ]
    for ax, series in zip(axes, panels):
        ax.clear()
        for key, label in series:
            ax.plot(t, history.get(key, []), label=label)
        ax.grid(True, alpha=0.3)
    axes[0].set_ylabel("depth (m)")
    axes[0].invert_yaxis()
    axes[0].legend(loc="lower right", fontsize=7)
    axes[1].set_ylabel("θ (rad)")
    axes[2].set_ylabel("U1 (kg)")
    axes[3].set_ylabel("U2 (m)")
    axes[3].set_xlabel("t (s)")
    figure.tight_layout()
    figure.canvas.draw()
    image = np.asarray(figure.canvas.buffer_rgba())[..., :3].copy()
    if human:
        plt.pause(0.001)
    return figure, image
