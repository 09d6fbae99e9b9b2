<?xml version="1.0"?>
<!-- Surfaces follow the trim path (fcs/*-cmd-norm) or, with ap/engage = 1, the autopilot's servo
     outputs (Systems/autopilot.xml). -->
<!-- Surfaces follow the normalised commands with +-25 deg travel; the throttle is shaped with
     airspeed. No servo lag here: JSBSim's trim runs with integration suspended (dt = 0), where a lag
     filter never moves, so the servo lag belongs to the autopilot system, engaged after trim. -->
<flight_control name="aerosonde-uav">
  <channel name="Pitch">
    <!-- JSBSim's trim moves the pitch trim, not the elevator command: sum them -->
    <summer name="fcs/pitch-trim-sum">
      <input> fcs/elevator-cmd-norm </input>
      <input> fcs/pitch-trim-cmd-norm </input>
      <clipto> <min> -1.0 </min> <max> 1.0 </max> </clipto>
    </summer>
    <switch name="fcs/elevator-total">
      <default value="fcs/pitch-trim-sum"/>
      <test value="ap/elevator-servo"> ap/engage GE 0.5 </test>
    </switch>
    <aerosurface_scale name="fcs/elevator-pos">
      <input> fcs/elevator-total </input>
      <range> <min> -0.4363 </min> <max> 0.4363 </max> </range>
      <output> fcs/elevator-pos-rad </output>
    </aerosurface_scale>
  </channel>
  <channel name="Roll">
    <switch name="fcs/aileron-total">
      <default value="fcs/aileron-cmd-norm"/>
      <test value="ap/aileron-servo"> ap/engage GE 0.5 </test>
    </switch>
    <aerosurface_scale name="fcs/aileron-pos">
      <input> fcs/aileron-total </input>
      <range> <min> -0.4363 </min> <max> 0.4363 </max> </range>
      <output> fcs/aileron-pos-rad </output>
    </aerosurface_scale>
  </channel>
  <channel name="Yaw">
    <switch name="fcs/rudder-total">
      <default value="fcs/rudder-cmd-norm"/>
      <test value="ap/rudder-servo"> ap/engage GE 0.5 </test>
    </switch>
    <aerosurface_scale name="fcs/rudder-pos">
      <input> fcs/rudder-total </input>
      <range> <min> -0.4363 </min> <max> 0.4363 </max> </range>
      <output> fcs/rudder-pos-rad </output>
    </aerosurface_scale>
  </channel>
  <channel name="Throttle">
    <switch name="fcs/throttle-total">
      <default value="fcs/throttle-cmd-norm"/>
      <test value="ap/throttle-servo"> ap/engage GE 0.5 </test>
    </switch>
    <fcs_function name="fcs/throttle-shaped">
      <!-- available thrust fraction (1 - V / 60 m/s), V in ft/s: 60 m/s = 196.85 ft/s -->
      <function>
        <product>
          <property> fcs/throttle-total </property>
          <max>
            <value> 0.0 </value>
            <difference>
              <value> 1.0 </value>
              <quotient> <property> velocities/vt-fps </property> <value> 196.85 </value> </quotient>
            </difference>
          </max>
        </product>
      </function>
      <clipto> <min> 0.0 </min> <max> 1.0 </max> </clipto>
      <output> fcs/throttle-pos-norm </output>
    </fcs_function>
  </channel>
</flight_control>
