"""What the harness needs to know about an airframe, measured from the airframe itself and kept as
data: ``airframe.json`` in its folder (written by ``harness aircraft prepare``).

Keys (schema ``harness-airframe/1``): ``name``; ``stall`` (``alpha_deg``: the angle of attack of the
lift coefficient's first maximum in a JSBSim alpha sweep, ``cl_max``, the sweep's ``speed`` and
``alphas_deg`` / ``cl``); ``level_trim`` (per speed tried: ``speed``, ``trimmed``, ``alpha_deg``,
``throttle``); ``turns`` (per trimmed speed: the largest steady level-turn ``max_bank_deg``,
``load_factor``, ``radius_min``); ``roll_authority`` (per design speed, a full-aileron coordinated
roll from level flight flown with the designed autopilot's rudder and elevator laws: ``speed``,
``roll_rate_deg_s`` the peak rate of the lift's bank, ``time_constant_s`` the time to 63 % of it,
``roll_accel_deg_s2`` their ratio; written by ``prepare`` and ``autopilot design`` after the design);
``engine`` (``kinds``: JSBSim's engine types, ``started``: how).
Nothing here is typed in for one airframe: a folder without ``airframe.json`` has no stall angle
(NaN), and the commands that need one say so.
"""

from __future__ import annotations

import json
import math
from functools import lru_cache
from pathlib import Path
from typing import Optional

from harness.airframe.folder import AircraftError, AircraftRef, aircraft_folder

FACTS_FILE = "airframe.json"
FACTS_SCHEMA = "harness-airframe/1"


def facts_path(aircraft: AircraftRef) -> Path:
    return aircraft_folder(aircraft) / FACTS_FILE


def read_facts(aircraft: AircraftRef) -> dict:
    """The airframe's ``airframe.json`` ({} when it has none).

    Raises
    ------
    AircraftError
        The file exists but is not the harness's airframe facts (one line naming file and field).
    """
    path = facts_path(aircraft)
    if not path.is_file():
        return {}
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as error:
        raise AircraftError(f"{path}: not readable JSON ({type(error).__name__})") from None
    if not isinstance(data, dict) or data.get("schema") != FACTS_SCHEMA:
        raise AircraftError(f"{path}: schema {data.get('schema') if isinstance(data, dict) else None!r} is not "
                            f"{FACTS_SCHEMA!r}")
    stall = data.get("stall", {}).get("alpha_deg") if isinstance(data.get("stall"), dict) else None
    if not isinstance(stall, (int, float)) or isinstance(stall, bool) or not math.isfinite(stall):
        raise AircraftError(f"{path}: stall.alpha_deg: expected a finite number, got {stall!r}")
    return data


def stall_alpha_deg(aircraft: AircraftRef) -> float:
    """The airframe's measured stall angle of attack (deg), NaN when it has no ``airframe.json``."""
    return _flight_facts(*_stamped(aircraft))[0]


def level_trim_range(aircraft: AircraftRef) -> Optional[tuple[float, float]]:
    """The lowest and highest speeds (m/s) where the airframe trims level (``airframe.json``'s
    ``level_trim_range``), None when it has no facts or trims nowhere. The flight code bounds the
    autopilot's airspeed reference to it (``ap/limit/speed-min-mps`` / ``-max-mps``)."""
    return _flight_facts(*_stamped(aircraft))[1]


def _stamped(aircraft: AircraftRef) -> tuple[str, Optional[int]]:
    path = facts_path(aircraft)
    return str(path), (path.stat().st_mtime_ns if path.is_file() else None)


@lru_cache(maxsize=64)
def _flight_facts(path: str, stamp: Optional[int]) -> tuple[float, Optional[tuple[float, float]]]:
    """(stall angle, level-trim range) of one airframe.json, keyed on the file's time: a new file is read again."""
    facts = read_facts(Path(path).parent) if stamp is not None else {}
    if not facts:
        return math.nan, None
    span = facts.get("level_trim_range")
    valid = (isinstance(span, list) and len(span) == 2
             and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in span)
             and 0 < span[0] <= span[1])
    if span is not None and not valid:
        raise AircraftError(f"{path}: level_trim_range: expected [lowest, highest] speeds in m/s or null, got {span!r}")
    return float(facts["stall"]["alpha_deg"]), (float(span[0]), float(span[1])) if valid else None


def roll_authority(aircraft: AircraftRef) -> list[dict]:
    """The airframe's measured roll authority (``airframe.json``'s ``roll_authority``): rows of
    ``speed``, ``roll_rate_deg_s``, ``roll_accel_deg_s2`` (m/s, deg/s, deg/s^2), sorted by speed.

    Raises
    ------
    AircraftError
        No such key (a folder prepared before it was measured) or a malformed row (one line naming
        the file and field).
    """
    path = facts_path(aircraft)
    rows = read_facts(aircraft).get("roll_authority")
    if not rows:
        raise AircraftError(f"{path}: roll_authority: missing; `harness aircraft prepare` measures it (the ideal "
                            "aircraft needs the airframe's roll rate and acceleration)")
    out = []
    for k, row in enumerate(rows):
        values = {}
        for key in ("speed", "roll_rate_deg_s", "roll_accel_deg_s2"):
            value = row.get(key) if isinstance(row, dict) else None
            if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value) or value <= 0:
                raise AircraftError(f"{path}: roll_authority[{k}].{key}: expected a positive number, got {value!r}")
            values[key] = float(value)
        out.append(values)
    return sorted(out, key=lambda r: r["speed"])
