"""The paper's altitude panel on its own: each aircraft's altitude over the
run, TCAS advisories marked where they were given (climb ▲, descend ▼, with
the target altitude), and where aircraft died."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from .mapplot import MapData, color_of  # noqa: E402


def draw_altitude(data: MapData, deaths_at: dict[str, float], path: Path | str,
                  targets: dict[tuple[float, str], float] | None = None) -> Path:
    """`deaths_at`: name -> mission time it was declared DEAD; `targets`:
    (time, name) of an advisory -> its target altitude."""
    m = data.mission
    fig, ax = plt.subplots(figsize=(11, 5))
    for name, track in data.tracks.items():
        if track:
            ax.plot([p[0] for p in track], [p[3] for p in track], color=color_of(m, name), lw=1.3,
                    label=name)
    for t, name, sense, _x, _y, alt in data.advisories:
        c = color_of(m, name)
        ax.plot(t, alt, marker="^" if sense > 0 else "v", color=c, mec="black", ms=10, ls="none")
        target = (targets or {}).get((t, name))
        if target is not None:
            ax.annotate(f"{'CLIMB' if sense > 0 else 'DESCEND'} {target:.0f} m", (t, alt),
                        textcoords="offset points", xytext=(6, 8 if sense > 0 else -14), fontsize=8,
                        color=c)
    for name, t in deaths_at.items():
        track = [p for p in data.tracks.get(name, []) if p[0] <= t + 1e-6]
        if track:
            ax.plot(t, track[-1][3], marker="X", color=color_of(m, name), mec="black", ms=13, ls="none")
            ax.annotate(f"{name} DEAD", (t, track[-1][3]), textcoords="offset points", xytext=(8, -4),
                        fontsize=9, weight="bold")
    ax.set_xlabel("mission time (s)")
    ax.set_ylabel("altitude above home (m)")
    ax.set_title(f"mission '{m.name}': altitude (▲▼ TCAS climb/descend advisories, X = died)")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right")
    fig.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
