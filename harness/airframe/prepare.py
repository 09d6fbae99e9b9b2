"""``harness aircraft prepare SRC --out DIR``: any JSBSim aircraft folder made flyable by the harness.

From ``SRC`` (``SRC/NAME.xml`` and the files it names; engines and systems from ``SRC/Engines``,
``SRC/Systems`` or, for a stock aircraft inside a JSBSim root, ``ROOT/engine`` and ``ROOT/systems``)
it writes ``DIR``, a self-contained aircraft folder:

1. the airframe's files as they are (the main file renamed ``DIR.name + '.xml'`` when ``DIR`` has
   another name than ``SRC``), its engines in ``Engines/`` and its systems in ``Systems/``;
2. the harness's systems, attached by ``<system file=.../>`` lines inserted before the airframe's
   own flight control: ``autopilot.xml`` (the control laws), ``autopilot-gains.xml`` (the design's
   gains), ``harness-bridge.xml`` (the autopilot's servo outputs into the airframe's
   ``fcs/*-cmd-norm`` commands, unless its flight control already switches on ``ap/engage``) and
   ``harness-defaults.xml`` (properties the airframe reads that only FlightGear defines, at 0);
3. ``airframe.json``, what the harness needs to know, measured (``harness.airframe.facts``; its roll
   authority flown with the designed autopilot, after step 4's design);
4. ``design/``: the autopilot design (design.json, design.md, plots) and the reduced-order model.

Nothing is written into ``SRC``; ``DIR`` appears whole at the end or not at all.
"""

from __future__ import annotations

import re
import shutil
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Callable, Optional, Sequence

from harness.airframe.facts import FACTS_FILE, FACTS_SCHEMA
from harness.airframe.folder import AircraftError, aircraft_folder
from harness.errors import InputError

SYSTEMS_TEMPLATES = Path(__file__).resolve().parent / "systems"
HARNESS_SYSTEMS = ("harness-defaults", "autopilot-gains", "autopilot", "harness-bridge")
ENGINE_KINDS = {"piston_engine": "piston", "turboprop_engine": "turboprop", "turbine_engine": "turbine",
                "electric_engine": "electric", "rocket_engine": "rocket"}


class PrepareError(AircraftError):
    """An aircraft folder ``prepare`` cannot turn into a flyable one (one line naming the file)."""


def _parse(path: Path) -> ET.Element:
    try:
        return ET.parse(path).getroot()
    except (OSError, ET.ParseError) as error:
        raise PrepareError(f"{path}: not readable XML ({type(error).__name__}: {str(error).splitlines()[0]})") from None


def _find(name: str, places: Sequence[Path]) -> Optional[Path]:
    for place in places:
        for candidate in (place / name, place / f"{name}.xml"):
            if candidate.is_file():
                return candidate
    return None


def _propulsion(source: Path, main: ET.Element) -> ET.Element:
    element = main.find("propulsion")
    if element is not None and element.get("file"):
        return _parse(source / element.get("file"))
    return element if element is not None else ET.Element("propulsion")


def engine_files(source: Path, main: ET.Element) -> dict[str, list[str]]:
    """The engine and thruster files the airframe names (``{"engine": [...], "thruster": [...]}``)."""
    propulsion = _propulsion(source, main)
    engines = [e.get("file") for e in propulsion.iter("engine") if e.get("file")]
    thrusters = [t.get("file") for t in propulsion.iter("thruster") if t.get("file")]
    return {"engine": list(dict.fromkeys(engines)), "thruster": list(dict.fromkeys(thrusters))}


def engine_kinds(engines_folder: Path, names: Sequence[str]) -> list[str]:
    """JSBSim's kind of each engine file (piston, turboprop, turbine, electric, rocket)."""
    kinds = []
    for name in names:
        path = _find(name, [engines_folder])
        tag = _parse(path).tag if path is not None else "missing"
        kinds.append(ENGINE_KINDS.get(tag, tag))
    return kinds


def _system_files(main: ET.Element) -> list[str]:
    return [s.get("file") for s in main.iter("system") if s.get("file")]


def _switches_on_engage(source: Path, main: ET.Element) -> bool:
    """Whether the airframe's own flight control already switches its surfaces to the autopilot."""
    texts = [ET.tostring(main, encoding="unicode")]
    flight = main.find("flight_control")
    if flight is not None and flight.get("file"):
        texts.append((source / flight.get("file")).read_text(encoding="utf-8", errors="replace"))
    return any("ap/elevator-servo" in text for text in texts)


def _insert_systems(text: str, names: Sequence[str]) -> str:
    """``<system file="NAME"/>`` lines for ``names`` inserted before the first system, autopilot,
    flight control or aerodynamics element of the main file (the harness's systems run before the
    airframe's own in each frame)."""
    match = re.search(r"^([ \t]*)<(system|autopilot|flight_control|aerodynamics)\b", text, flags=re.MULTILINE)
    if match is None:
        raise PrepareError("the aircraft file has no flight_control or aerodynamics element to attach systems before")
    indent = match.group(1)
    lines = "".join(f'{indent}<system file="{name}"/>\n' for name in names)
    note = f"{indent}<!-- attached by harness aircraft prepare -->\n"
    return text[:match.start()] + note + lines + text[match.start():]


def _bridge_xml(engines: int) -> str:
    throttles = "".join(f'''    <switch name="harness/bridge/throttle-{i}">
      <default value="fcs/throttle-cmd-norm[{i}]"/>
      <test value="ap/throttle-servo"> ap/engage GE 0.5 </test>
      <output> fcs/throttle-cmd-norm[{i}] </output>
    </switch>
''' for i in range(engines))
    return (SYSTEMS_TEMPLATES / "harness-bridge.xml").read_text(encoding="utf-8").replace("THROTTLES\n", throttles)


def _defaults_xml(properties: Sequence[str]) -> str:
    lines = "".join(f'  <property value="0"> {name} </property>\n' for name in properties)
    return ('<?xml version="1.0"?>\n<!-- Properties the airframe reads that only FlightGear defines, held at 0 '
            '(written by harness aircraft prepare). -->\n<system name="harness-defaults">\n' + lines + "</system>\n")


def missing_properties(folder: Path, speed: float, tries: int = 50) -> list[str]:
    """The properties the airframe reads that JSBSim alone does not define (FlightGear's
    ``/controls/...``), found by initialising it and defining each one JSBSim reports missing."""
    from harness.airframe.model import FT, load_aircraft

    fdm = load_aircraft(folder)
    found: list[str] = []
    for _ in range(tries):
        fdm["ic/h-sl-ft"] = 300.0 / FT
        fdm["ic/vt-fps"] = speed / FT
        try:
            fdm.run_ic()
            return found
        except Exception as error:  # JSBSim's LogExceptionError names the property
            match = re.search(r"The property (\S+) does not exist", str(error))
            if match is None:
                reason = str(error).strip().splitlines()[0]
                raise PrepareError(f"{folder}: JSBSim cannot initialise it: {reason}") from None
            found.append(match.group(1))
            fdm[match.group(1)] = 0.0
    raise PrepareError(f"{folder}: more than {tries} undefined properties")


def stage_folder(source: Path, stage: Path, name: str, log: Callable[[str], None] = print) -> dict:
    """Copy ``source`` into ``stage`` (named ``name``) with its engines and systems and the
    harness's systems attached; returns what was done (for airframe.json)."""
    main_path = source / f"{source.name}.xml"
    main = _parse(main_path)
    root = source.parent.parent  # a stock aircraft's JSBSim root (ROOT/aircraft/NAME)
    shutil.copytree(source, stage, ignore=shutil.ignore_patterns("design", FACTS_FILE, "__pycache__"))
    if name != source.name:
        (stage / f"{source.name}.xml").rename(stage / f"{name}.xml")
    (stage / "Engines").mkdir(exist_ok=True)
    (stage / "Systems").mkdir(exist_ok=True)
    files = engine_files(source, main)
    for kind, names in files.items():
        for entry in names:
            if _find(entry, [stage / "Engines"]) is not None:
                continue
            found = _find(entry, [source / "Engines", root / "engine", source])
            if found is None:
                raise PrepareError(f"{main_path}: {kind} file {entry!r} not found in {source / 'Engines'} nor "
                                   f"{root / 'engine'}")
            shutil.copy2(found, stage / "Engines" / found.name)
    own_systems = [s for s in _system_files(main) if s not in HARNESS_SYSTEMS]
    for entry in own_systems:
        if _find(entry, [stage / "Systems", stage]) is None:
            found = _find(entry, [root / "systems"])
            if found is None:
                raise PrepareError(f"{main_path}: system file {entry!r} not found")
            shutil.copy2(found, stage / "Systems" / found.name)
    engines = len(files["engine"]) and len(list(_propulsion(source, main).iter("engine")))
    bridge = not _switches_on_engage(source, main)
    shutil.copy2(SYSTEMS_TEMPLATES / "autopilot.xml", stage / "Systems" / "autopilot.xml")
    from harness.airframe.design import neutral_gains_xml

    (stage / "Systems" / "autopilot-gains.xml").write_text(neutral_gains_xml(), encoding="utf-8")
    if bridge:
        (stage / "Systems" / "harness-bridge.xml").write_text(_bridge_xml(engines), encoding="utf-8")
    attached = [s for s in ("autopilot-gains", "autopilot") + (("harness-bridge",) if bridge else ())
                if s not in _system_files(main)]
    main_text = (stage / f"{name}.xml").read_text(encoding="utf-8")
    if attached:
        main_text = _insert_systems(main_text, attached)
        (stage / f"{name}.xml").write_text(main_text, encoding="utf-8")
    return {"source": str(source.name), "engine_files": files, "engines": engines, "bridge": bridge,
            "attached_systems": attached, "kinds": engine_kinds(stage / "Engines", files["engine"])}


def attach_defaults(stage: Path, name: str, speed: float) -> list[str]:
    """Find the properties only FlightGear defines and hold them at 0 in ``Systems/harness-defaults.xml``."""
    missing = missing_properties(stage, speed)
    if missing:
        (stage / "Systems" / "harness-defaults.xml").write_text(_defaults_xml(missing), encoding="utf-8")
        path = stage / f"{name}.xml"
        text = path.read_text(encoding="utf-8")
        if 'file="harness-defaults"' not in text:
            path.write_text(_insert_systems(text, ["harness-defaults"]), encoding="utf-8")
    return missing


def measure_airframe(folder: Path, speeds: Sequence[float], trim_speeds: Sequence[float],
                     stall: Optional[dict] = None) -> dict:
    """The measured part of airframe.json: stall from the lift (``stall``, when already measured),
    level trims, steady turns."""
    from harness.airframe.measure import measure_stall
    from harness.airframe.model import TrimError, load_aircraft, trim, turn_envelope

    if stall is None:
        stall = measure_stall(folder, float(speeds[len(speeds) // 2]))
    level = []
    for speed in trim_speeds:
        try:
            point = trim(load_aircraft(folder), float(speed), aircraft=folder)
            level.append({"speed": float(speed), "trimmed": True, "alpha_deg": point.alpha_deg,
                          "throttle": point.throttle, "elevator": point.elevator})
        except TrimError:
            level.append({"speed": float(speed), "trimmed": False})
    trimmed = [row["speed"] for row in level if row["trimmed"]]
    turns = turn_envelope(folder, [v for v in speeds if v in trimmed]) if trimmed else []
    return {"stall": stall, "level_trim": level,
            "level_trim_range": [min(trimmed), max(trimmed)] if trimmed else None, "turns": turns}


def facts_document(name: str, staged: dict, measured: dict, defaults: Sequence[str]) -> dict:
    return {"schema": FACTS_SCHEMA, "name": name, "source": staged["source"], **measured,
            "engine": {"count": staged["engines"], "files": staged["engine_files"], "kinds": staged["kinds"],
                       "started": "propulsion/engine[i]/set-running = 1 for every engine not running after "
                                  "load (JSBSim's in-flight start)"},
            "systems": {"attached": staged["attached_systems"], "bridge": staged["bridge"],
                        "defaults": list(defaults)}}


DEFAULT_SPEEDS = (20.0, 24.0, 28.0, 32.0)  # the paper's V_min .. V_max: what the scenarios fly


def prepare(src: str, out: Path, speeds: Sequence[float] = DEFAULT_SPEEDS,
            trim_speeds: Optional[Sequence[float]] = None, command: str = "",
            log: Callable[[str], None] = print) -> dict:
    """Prepare the aircraft folder ``src`` (a path or a shipped name) into ``out``; returns a summary:
    ``out``, ``facts`` (airframe.json), ``checks`` (the design's flown checks), ``disagreements``
    (the checks that disagree with the design, "loop at speed"), ``margins_met``.

    Raises
    ------
    PrepareError, AircraftError, TrimError
        Bad input (one line); nothing is written.
    """
    import json
    import os
    import tempfile

    from harness.airframe.calibrate import MODEL_FILE, calibrate
    from harness.airframe.design import design_aircraft
    from harness.airframe.design_report import all_margins_met, write_design
    from harness.airframe.flight_tests import fly_design
    from harness.airframe.measure import measure_stall
    from harness.atomic import fsync_path, null_if_not_finite, write_json

    source = aircraft_folder(src)
    out = Path(out).expanduser().resolve()
    if out.exists():
        raise PrepareError(f"--out {out}: exists; prepare writes a new folder (remove it or choose another)")
    if out == source or source in out.parents:
        raise PrepareError(f"--out {out}: inside the source folder {source}; the source is never written")
    if not out.parent.is_dir():
        raise PrepareError(f"--out {out}: no folder {out.parent}")
    name = out.name
    speeds = [float(v) for v in speeds]
    trim_speeds = [float(v) for v in (trim_speeds or _trim_grid(speeds))]
    holder = Path(tempfile.mkdtemp(prefix=".prepare-", dir=out.parent))
    try:
        stage = holder / name
        log(f"copying {source} with its engines and systems")
        staged = stage_folder(source, stage, name, log)
        staged["source"] = str(src)  # as the user named it (a shipped name, or the path given)
        defaults = attach_defaults(stage, name, speeds[0])
        log(f"stall angle from the airframe's lift (alpha sweep at {speeds[len(speeds) // 2]:g} m/s)")
        stall = measure_stall(stage, speeds[len(speeds) // 2])
        write_json(stage / FACTS_FILE, {"schema": FACTS_SCHEMA, "name": name, "stall": stall})
        log("level trims and steady turns")
        facts = null_if_not_finite(facts_document(name, staged, measure_airframe(stage, speeds, trim_speeds, stall),
                                                    defaults))
        write_json(stage / FACTS_FILE, facts)  # strict JSON: a speed with no steady turn has no alpha (null)
        untrimmed = [row["speed"] for row in facts["level_trim"] if not row["trimmed"] and row["speed"] in speeds]
        if untrimmed:
            missing = ", ".join(f"{v:g}" for v in untrimmed)
            if facts.get("level_trim_range") is None:
                tried = [row["speed"] for row in facts["level_trim"]]
                kinds = ", ".join(facts.get("engine", {}).get("kinds", [])) or "none found"
                raise PrepareError(f"{source}: it trims level at none of the speeds tried ({min(tried):g} to "
                                   f"{max(tried):g} m/s; engines: {kinds}): its engines may need controls or a "
                                   "start the harness does not give (docs/aircraft.md, Engines)")
            raise PrepareError(f"{source}: no level trim at {missing} m/s of the design speeds (it trims from "
                               f"{_range(facts)}); choose --speeds inside that range")
        log("autopilot design and its flown checks")
        design = design_aircraft(str(stage), speeds)
        design["flown"] = fly_design(design, command)
        design["aircraft"] = name
        write_design(design, stage, command)
        facts["roll_authority"] = design["flown"]["roll_authority"]  # flown with the design's own laws
        write_json(stage / FACTS_FILE, null_if_not_finite(facts))
        log("reduced-order model")
        model = calibrate(str(stage), speeds=speeds)
        model["aircraft"] = name
        model["command"] = command
        write_json(stage / "design" / MODEL_FILE, model)
        for item in stage.rglob("*"):
            if item.is_file():
                fsync_path(item)
        os.replace(stage, out)
        fsync_path(out.parent)
    except InputError as error:  # a TrimError, an AircraftError: name the source, not the staging copy
        raise PrepareError(str(error).replace(str(holder / name), str(source))) from None
    finally:
        shutil.rmtree(holder, ignore_errors=True)
    checks = design["flown"]["checks"]
    bad = [f"{c['loop']} at {c['speed']:g} m/s" for c in checks if not c["agrees"]]
    return {"out": str(out), "facts": json.loads((out / FACTS_FILE).read_text()), "checks": checks,
            "disagreements": bad, "margins_met": all_margins_met(design), "lateral": design["flown"]["lateral"]}


def _trim_grid(speeds: Sequence[float]) -> list[float]:
    """Level trims tried from 0.7 x the lowest design speed to 1.5 x the highest, 2 m/s apart, and the
    design speeds themselves."""
    low, high = 0.7 * min(speeds), 1.5 * max(speeds)
    grid = {round(low + 2.0 * k, 3) for k in range(int((high - low) / 2.0) + 1)} | set(speeds)
    return sorted(grid)


def _range(facts: dict) -> str:
    span = facts.get("level_trim_range")
    return "nowhere in the speeds tried" if span is None else f"{span[0]:g} to {span[1]:g} m/s"
