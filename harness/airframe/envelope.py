"""The scenario's envelope against the airframe's, before anything flies.

A scenario asks the aircraft for level flight from V_min to V_max and for lateral accelerations up
to a_y_max, a coordinated bank of atan(a_y_max / g). :func:`envelope_exceedances` compares that
with what ``airframe.json`` measured (level trims, the steepest steady level turn at each design
speed) and with the autopilot's bank limit, and says what the airframe cannot fly, one line each.
"""

from __future__ import annotations

from harness.airframe.facts import FACTS_FILE, read_facts
from harness.airframe.folder import aircraft_folder
from harness.airframe.model import coordinated_bank_deg
from harness.errors import InputError


class EnvelopeError(InputError):
    """The airframe cannot fly what the scenario asks (one line naming the speed and the limit)."""


def envelope_exceedances(scenario) -> list[str]:
    """What ``scenario``'s JSBSim airframe cannot fly of its envelope (empty: nothing), measured
    against the airframe's ``airframe.json``."""
    from harness.world.scenario import resolve_params

    settings = scenario.jsbsim
    params = resolve_params(scenario)
    folder = aircraft_folder(settings.aircraft)
    facts = read_facts(settings.aircraft)
    if not facts:
        return [f"aircraft {settings.aircraft}: no {FACTS_FILE} in {folder} (its measured trims and turns); "
                "make a flyable folder with `harness aircraft prepare`"]
    problems = []
    span = facts.get("level_trim_range")
    for label, speed in (("V_min", params.v_min), ("V_max", params.v_max)):
        if span is None or not span[0] - 1e-6 <= speed <= span[1] + 1e-6:
            where = "nowhere in the speeds tried" if span is None else f"from {span[0]:g} to {span[1]:g} m/s"
            problems.append(f"aircraft {settings.aircraft}: no level trim at {label} {speed:g} m/s (it trims "
                            f"{where}; {FACTS_FILE})")
    needed = coordinated_bank_deg(params.ay_max)
    if needed > settings.bank_limit_deg:
        problems.append(f"aircraft {settings.aircraft}: a_y_max {params.ay_max:g} m/s^2 needs {needed:.1f} deg of "
                        f"bank, beyond the autopilot's bank limit jsbsim.bank_limit_deg {settings.bank_limit_deg:g}")
    for turn in facts.get("turns", []):
        speed = turn["speed"]
        if params.v_min - 1e-6 <= speed <= params.v_max + 1e-6 and turn["max_bank_deg"] < needed:
            problems.append(f"aircraft {settings.aircraft}: a_y_max {params.ay_max:g} m/s^2 needs {needed:.1f} deg "
                            f"of bank; at {speed:g} m/s its steepest steady level turn is {turn['max_bank_deg']:g} "
                            f"deg ({FACTS_FILE})")
    return problems


def envelope_speeds(scenario) -> list[float]:
    """The speeds (m/s) at which a scenario's envelope is checked on its airframe, the one rule every
    check uses: the airframe's measured speeds (``airframe.json``'s ``turns``, its design speeds) inside
    the scenario's [V_min, V_max], with V_min and V_max themselves."""
    from harness.world.scenario import resolve_params

    params = resolve_params(scenario)
    facts = read_facts(scenario.jsbsim.aircraft)
    inside = {float(t["speed"]) for t in facts.get("turns", [])
              if params.v_min - 1e-6 <= t["speed"] <= params.v_max + 1e-6}
    return sorted(inside | {float(params.v_min), float(params.v_max)})


def sweep_speeds(scenario) -> list[float]:
    """The turn sweep's speeds: V_min, the middle of the scenario's range and V_max."""
    from harness.world.scenario import resolve_params

    params = resolve_params(scenario)
    return sorted({float(params.v_min), round(0.5 * (params.v_min + params.v_max), 3), float(params.v_max)})


def check_envelope(scenario, allow: bool = False) -> list[str]:
    """Raise :class:`EnvelopeError` with the first exceedance unless ``allow``; returns them all."""
    problems = envelope_exceedances(scenario)
    if problems and not allow:
        more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
        raise EnvelopeError(f"{problems[0]}{more}; --allow-envelope-exceedance flies it anyway")
    return problems
