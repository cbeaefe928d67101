"""The run's map, drawn like the paper's figures: waypoints, survey zones and
their lanes, each aircraft's track in its colour, where aircraft died, and
where TCAS advisories were given; and the altitude panel beside it."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import Polygon  # noqa: E402

from ..coverage import Lane  # noqa: E402
from ..mission.model import InspectTask, Mission  # noqa: E402


@dataclass(frozen=True)
class MapData:
    mission: Mission
    tracks: dict[str, list[tuple[float, float, float, float]]]   # name -> (t, x, y, alt)
    lanes: dict[str, list[Lane]]                                 # task -> lanes
    deaths: dict[str, tuple[float, float, float]]                # name -> (x, y, alt)
    advisories: list[tuple[float, str, int, float, float, float]]   # (t, name, sense, x, y, alt)


# Pure yellow vanishes on white paper: draw it a shade darker.
_ON_WHITE = {"yellow": "#e6b800", "white": "#999999"}


def color_of(mission: Mission, name: str) -> str:
    """The aircraft's colour, as drawn on white."""
    color = mission.aircraft_named(name).color
    return _ON_WHITE.get(color, color)




def draw(data: MapData, path: Path | str) -> Path:
    m = data.mission
    fig, (ax, axz) = plt.subplots(1, 2, figsize=(15, 7), gridspec_kw={"width_ratios": [1.15, 1]})
    for task in m.tasks:
        if isinstance(task, InspectTask):
            x, y = m.waypoint(task.point).xy
            ax.plot(x, y, marker="o", ms=16, mfc="none", mec="#3182bd", mew=2)
            ax.annotate(task.name, (x, y), textcoords="offset points", xytext=(10, -14),
                        fontsize=9, color="#08519c")
            continue
        zone = m.zone(task)
        ax.add_patch(Polygon(zone, closed=True, facecolor="#9ecae1", alpha=0.25,
                             edgecolor="#3182bd", lw=1.5))
        xs, ys = [p[0] for p in zone], [p[1] for p in zone]
        ax.text(sum(xs) / len(xs), max(ys) - 8, task.name, ha="center", va="top", fontsize=11,
                color="#08519c", alpha=0.8)
        for lane in data.lanes.get(task.name, []):
            ax.plot([lane.start[0], lane.end[0]], [lane.start[1], lane.end[1]], ls=":",
                    color="#3182bd", lw=0.8)
    for wp in m.waypoints.values():
        ax.plot(wp.x, wp.y, marker="^", color="black", ms=6)
        ax.annotate(wp.name, (wp.x, wp.y), textcoords="offset points", xytext=(4, 4), fontsize=8)
    for name, track in data.tracks.items():
        if not track:
            continue
        color = color_of(m, name)
        xs, ys = [p[1] for p in track], [p[2] for p in track]
        ax.plot(xs, ys, color=color, lw=1.3, label=name)
        axz.plot([p[0] for p in track], [p[3] for p in track], color=color, lw=1.3, label=name)
    for name, (x, y, _) in data.deaths.items():
        ax.plot(x, y, marker="X", color=color_of(m, name), mec="black", ms=14)
        ax.annotate(f"{name} DEAD", (x, y), textcoords="offset points", xytext=(8, -12),
                    fontsize=9, weight="bold")
    for t, name, sense, x, y, alt in data.advisories:
        marker = "^" if sense > 0 else "v"
        ax.plot(x, y, marker=marker, color=color_of(m, name), mec="black", ms=9)
        axz.plot(t, alt, marker=marker, color=color_of(m, name), mec="black", ms=9)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x east (m)")
    ax.set_ylabel("y north (m)")
    ax.set_title(f"mission '{m.name}': tracks (X = died, ▲▼ = TCAS climb/descend)")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right")
    axz.set_xlabel("mission time (s)")
    axz.set_ylabel("altitude above home (m)")
    axz.set_title("altitude (TCAS advisories marked)")
    axz.grid(alpha=0.3)
    return save_figure(fig, path)


def save_figure(fig, path: Path | str) -> Path:
    """Lay out, write the PNG (folders made as needed) and free the figure."""
    fig.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
