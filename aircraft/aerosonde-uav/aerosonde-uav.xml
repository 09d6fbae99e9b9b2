<?xml version="1.0"?>
<!--
  A small fixed-wing UAV in the paper's envelope (20-32 m/s), written by this project from the
  Aerosonde coefficient set published in Beard & McLain, "Small Unmanned Aircraft: Theory and
  Practice" (Princeton University Press, 2012), appendix E / chapter 4 (see SOURCES.md). Electric
  propulsion: JSBSim's electric_engine driving a direct thruster, its thrust shaped with airspeed in
  FlightControl.xml. One file per part.
-->
<fdm_config name="aerosonde-uav" version="2.0" release="BETA">
  <fileheader>
    <author>fixed-wing encirclement harness</author>
    <description>Aerosonde-class small UAV, 11 kg, electric, coordinated-turn studies</description>
  </fileheader>
  <metrics file="Metrics.xml"/>
  <mass_balance file="Mass.xml"/>
  <ground_reactions file="Gear.xml"/>
  <propulsion file="Propulsion.xml"/>
  <!-- Autopilot (Systems/): gains written by `harness autopilot design`, laws hand-written; both run
       before the FCS, which switches to the autopilot's outputs when ap/engage is 1. -->
  <system file="autopilot-gains"/>
  <system file="autopilot"/>
  <flight_control file="FlightControl.xml"/>
  <aerodynamics file="Aero.xml"/>
</fdm_config>
