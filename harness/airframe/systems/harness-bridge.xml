<?xml version="1.0"?>
<!--
  Bridge from the harness's autopilot (autopilot.xml) to an airframe's own flight control, written
  by `harness aircraft prepare` for airframes whose flight control does not switch to the
  autopilot itself. With ap/engage >= 0.5 it writes the autopilot's servo outputs into the
  normalised commands every JSBSim flight control reads (fcs/aileron-cmd-norm, fcs/rudder-cmd-norm,
  fcs/elevator-cmd-norm, fcs/throttle-cmd-norm[i]); with ap/engage < 0.5 it leaves them as they are
  (JSBSim's trim sets them). The autopilot's elevator servo is the whole surface command, trim
  included: the bridge subtracts the pitch trim the flight control adds (fcs/pitch-trim-cmd-norm).
  It runs before the flight control in each frame (it is listed before it).
  THROTTLES is replaced by one switch per engine.
-->
<system name="harness-bridge">
  <channel name="harness bridge">
    <switch name="harness/bridge/aileron">
      <default value="fcs/aileron-cmd-norm"/>
      <test value="ap/aileron-servo"> ap/engage GE 0.5 </test>
      <output> fcs/aileron-cmd-norm </output>
    </switch>
    <switch name="harness/bridge/rudder">
      <default value="fcs/rudder-cmd-norm"/>
      <test value="ap/rudder-servo"> ap/engage GE 0.5 </test>
      <output> fcs/rudder-cmd-norm </output>
    </switch>
    <fcs_function name="harness/bridge/elevator-engaged">
      <function>
        <difference>
          <property> ap/elevator-servo </property>
          <property> fcs/pitch-trim-cmd-norm </property>
        </difference>
      </function>
    </fcs_function>
    <switch name="harness/bridge/elevator">
      <default value="fcs/elevator-cmd-norm"/>
      <test value="harness/bridge/elevator-engaged"> ap/engage GE 0.5 </test>
      <output> fcs/elevator-cmd-norm </output>
    </switch>
THROTTLES
  </channel>
</system>
