<?xml version="1.0"?>
<!-- With a direct thruster JSBSim hands the engine power, in ft lbf/s, to the thruster as thrust in
     lbf: thrust_lbf = 0.7376 * P_W * throttle. 15.24 W is 11.24 lbf = 50 N of static thrust; the
     flight control scales the throttle by (1 - V / 60 m/s) so that thrust falls with airspeed
     like a fixed-pitch propeller's (SOURCES.md). -->
<electric_engine name="electric_motor">
  <power unit="WATTS"> 15.24 </power>
</electric_engine>
