"""QGroundControl `.plan` files (JSON), written the way QGroundControl saves
them and MAVSDK's `import_qgroundcontrol_mission` reads them.

Rules taken from the real readers (QGC's PlanMasterController, MissionItem,
SurveyComplexItem, TransectStyleComplexItem; MAVSDK's mission_import.cpp):
- top level: fileType "Plan", version 1, groundStation; `mission` version 2,
  `geoFence` version 2 and `rallyPoints` version 2 must all be present
  (MAVSDK refuses a plan without geoFence or rallyPoints);
- home is not an item: it is `plannedHomePosition` [lat, lon, AMSL], and
  MAVSDK puts it back at seq 0 for ArduPilot;
- a SimpleItem holds `params` [p1, p2, p3, p4, lat, lon, alt] in degrees,
  `null` for NaN, the frame without `_INT`;
- a survey is a ComplexItem (complexItemType "survey", version 5) with its
  polygon [lat, lon] and, under `TransectStyleComplexItem` (version 2),
  `Items`: the expanded SimpleItems, which is all MAVSDK flies.
"""
from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from ..link.wire import MissionItem
from .wpl import degrees, text_frame

GROUND_STATION = "mavcoop"


@dataclass(frozen=True)
class SurveySpan:
    """Items ``first..last`` (indexes into the item list) are a survey's
    lanes over ``polygon`` [(lat, lon)], flown ``spacing`` m apart at
    ``altitude`` m above home."""

    first: int
    last: int
    polygon: tuple[tuple[float, float], ...]
    spacing: float
    altitude: float


@dataclass(frozen=True)
class FencePolygon:
    polygon: tuple[tuple[float, float], ...]   # (lat, lon)
    inclusion: bool = True


@dataclass(frozen=True)
class FenceCircle:
    center: tuple[float, float]                # (lat, lon)
    radius: float
    inclusion: bool = True


@dataclass
class PlanExtras:
    fence: list[FencePolygon | FenceCircle] = field(default_factory=list)
    rally: list[tuple[float, float, float]] = field(default_factory=list)   # lat, lon, rel alt


def _json_num(value: float) -> float | None:
    return None if math.isnan(value) else float(value)


def simple_item(item: MissionItem, jump_id: int) -> dict[str, Any]:
    lat, lon = degrees(item)
    return {
        "autoContinue": bool(item.autocontinue),
        "command": item.command,
        "doJumpId": jump_id,
        "frame": text_frame(item.frame),
        "params": [_json_num(item.param1), _json_num(item.param2), _json_num(item.param3),
                   _json_num(item.param4), lat, lon, _json_num(item.z)],
        "type": "SimpleItem",
    }


def _survey_item(span: SurveySpan, items: Sequence[MissionItem], first_jump: int) -> dict[str, Any]:
    inner = [simple_item(it, first_jump + k) for k, it in enumerate(items)]
    transects = [list(degrees(it)) for it in items]
    return {
        "TransectStyleComplexItem": {
            "CameraCalc": {
                "AdjustedFootprintFrontal": span.spacing,
                "AdjustedFootprintSide": span.spacing,
                "CameraName": "Manual (no camera specs)",
                "DistanceMode": 1,             # altitude relative to home
                "DistanceToSurface": span.altitude,
                "version": 2,
            },
            "CameraShots": 0,
            "CameraTriggerInTurnAround": True,
            "HoverAndCapture": False,
            "Items": inner,
            "Refly90Degrees": False,
            "TurnAroundDistance": 0,
            "VisualTransectPoints": transects,
            "version": 2,
        },
        "angle": 0,
        "complexItemType": "survey",
        "entryLocation": 0,
        "flyAlternateTransects": False,
        "polygon": [[lat, lon] for lat, lon in span.polygon],
        "splitConcavePolygons": False,
        "type": "ComplexItem",
        "version": 5,
    }


def plan_document(items: Sequence[MissionItem], home: tuple[float, float, float], *,
                  home_at_seq0: bool, firmware_type: int, vehicle_type: int,
                  cruise_speed: float, hover_speed: float,
                  surveys: Sequence[SurveySpan] = (), extras: PlanExtras | None = None) -> dict:
    """The .plan for one vehicle's mission as uploaded. With ``home_at_seq0``
    (ArduPilot) item 0 is home and becomes plannedHomePosition instead."""
    body = list(items[1:]) if home_at_seq0 else list(items)
    shift = 1 if home_at_seq0 else 0
    spans = {s.first - shift: s for s in surveys}
    out: list[dict] = []
    jump = 1
    i = 0
    while i < len(body):
        span = spans.get(i)
        if span is not None:
            chunk = body[i:span.last - shift + 1]
            out.append(_survey_item(span, chunk, jump))
            jump += len(chunk)
            i += len(chunk)
            continue
        out.append(simple_item(body[i], jump))
        jump += 1
        i += 1
    extras = extras or PlanExtras()
    polygons = [{"inclusion": f.inclusion, "polygon": [[a, b] for a, b in f.polygon], "version": 1}
                for f in extras.fence if isinstance(f, FencePolygon)]
    circles = [{"circle": {"center": list(f.center), "radius": f.radius}, "inclusion": f.inclusion,
                "version": 1} for f in extras.fence if isinstance(f, FenceCircle)]
    return {
        "fileType": "Plan",
        "geoFence": {"circles": circles, "polygons": polygons, "version": 2},
        "groundStation": GROUND_STATION,
        "mission": {
            "cruiseSpeed": cruise_speed,
            "firmwareType": firmware_type,
            "globalPlanAltitudeMode": 1,
            "hoverSpeed": hover_speed,
            "items": out,
            "plannedHomePosition": [home[0], home[1], home[2]],
            "vehicleType": vehicle_type,
            "version": 2,
        },
        "rallyPoints": {"points": [[a, b, c] for a, b, c in extras.rally], "version": 2},
        "version": 1,
    }


def dumps(document: dict) -> str:
    """JSON text as QGC writes it (indented; NaN never appears: it is null)."""
    return json.dumps(document, indent=4, allow_nan=False) + "\n"
