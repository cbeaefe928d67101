"""The paper's altitude panel on its own: each aircraft's altitude over the
run, TCAS advisories marked where they were given (climb ▲, descend ▼, with
the target altitude) and shaded until the aircraft was cleared of the
conflict, and where aircraft died. With advisories, a second panel zooms on
them, as the paper's Figure 5 does."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from .mapplot import MapData, color_of, save_figure  # noqa: E402

ZOOM_BEFORE, ZOOM_AFTER = 15.0, 25.0   # s around the advisories in the zoomed panel


def _panel(ax, data: MapData, deaths_at: dict[str, float], targets: dict[tuple[float, str], float],
           spans: list[tuple[float, float, str]], window: tuple[float, float] | None) -> None:
    m = data.mission
    for name, track in data.tracks.items():
        pts = [p for p in track if window is None or window[0] <= p[0] <= window[1]]
        if pts:
            ax.plot([p[0] for p in pts], [p[3] for p in pts], color=color_of(m, name), lw=1.3, label=name)
    for t0, t1, name in spans:
        ax.axvspan(t0, t1, color=color_of(m, name), alpha=0.12, lw=0)
    for t, name, sense, _x, _y, alt in data.advisories:
        c = color_of(m, name)
        ax.plot(t, alt, marker="^" if sense > 0 else "v", color=c, mec="black", ms=10, ls="none")
        target = targets.get((t, name))
        if target is not None:
            ax.annotate(f"{name}: {'CLIMB' if sense > 0 else 'DESCEND'} to {target:.0f} m", (t, alt),
                        textcoords="offset points", xytext=(6, 8 if sense > 0 else -14), fontsize=8, color=c)
    for name, t in deaths_at.items():
        track = [p for p in data.tracks.get(name, []) if p[0] <= t + 1e-6]
        if track and (window is None or window[0] <= t <= window[1]):
            ax.plot(t, track[-1][3], marker="X", color=color_of(m, name), mec="black", ms=13, ls="none")
            ax.annotate(f"{name} DEAD", (t, track[-1][3]), textcoords="offset points", xytext=(8, -4),
                        fontsize=9, weight="bold")
    ax.set_xlabel("mission time (s)")
    ax.set_ylabel("altitude above home (m)")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right")


def draw_altitude(data: MapData, deaths_at: dict[str, float], path: Path | str,
                  targets: dict[tuple[float, str], float] | None = None,
                  spans: list[tuple[float, float, str]] | None = None) -> Path:
    """`deaths_at`: name -> mission time it was declared DEAD; `targets`:
    (time, name) of an advisory -> its target altitude; `spans`: (start,
    end, name) of each manoeuvre."""
    targets, spans = targets or {}, spans or []
    zoom = bool(data.advisories)
    fig, axes = plt.subplots(2 if zoom else 1, 1, figsize=(11, 9 if zoom else 5), squeeze=False)
    _panel(axes[0][0], data, deaths_at, targets, spans, None)
    axes[0][0].set_title(f"mission '{data.mission.name}': altitude "
                         "(▲▼ TCAS climb/descend advisories, shaded until clear; X = died)")
    if zoom:
        times = [a[0] for a in data.advisories] + [s[1] for s in spans]
        window = (max(0.0, min(times) - ZOOM_BEFORE), max(times) + ZOOM_AFTER)
        ax = axes[1][0]
        _panel(ax, data, deaths_at, targets, spans, window)
        ax.set_xlim(*window)
        ax.set_title(f"the advisories, {window[0]:.0f} s to {window[1]:.0f} s (the paper's Figure 5)")
    return save_figure(fig, path)
