<?xml version="1.0"?>
<!--
  Acceleration-tracking autopilot: the control laws, run inside JSBSim's C++ step. The gains and
  feed-forward tables it reads (ap/gain/*, ap/ff/*) come from autopilot-gains.xml, written by
  `harness autopilot design`; this file is hand-written and holds no numbers from the design.

  Inputs (set by the flight code, SI, aircraft conventions):
    ap/engage              0 = surfaces and throttle on the trim path (fcs/*-cmd-norm), 1 = autopilot
    ap/ay-cmd-mps2         lateral acceleration, positive turning right (positive bank)
    ap/speed-cmd-mps       airspeed reference at time ap/ramp-start-sec ...
    ap/speed-rate-cmd-mps2 ... and its rate (the a_x command) from then on
    ap/altitude-cmd-m      altitude to hold
    ap/aileron-test-bias   added to the roll law's aileron command before its clip (0 in flight; the
                           flight tests set +-100 to hold full aileron with every other law engaged)
  Outputs: ap/aileron-servo, ap/elevator-servo, ap/rudder-servo, ap/throttle-servo (FlightControl.xml
  switches to them when engaged). A limit clips each command: the bank command before its limit
  (ap/bank-cmd-raw-rad) and the clipped surface and throttle commands (ap/aileron-cmd-raw,
  ap/rudder-cmd-raw, ap/throttle-cmd-raw, ap/elevator-cmd-raw) tell the flight code which limits
  hold (a command at its limit is saturated).
  Servo lag (50 ms) is modelled here, not in the FCS: trim runs with integration suspended.

  A channel runs every frame unless its execrate says otherwise, and each component costs run time
  every frame it runs: a value used once is written where it is used rather than as a component of
  its own.
-->
<system name="autopilot">
  <property value="0"> ap/engage </property>
  <property value="0"> ap/ay-cmd-mps2 </property>
  <property value="0"> ap/aileron-test-bias </property>
  <property value="20"> ap/speed-cmd-mps </property>
  <property value="0"> ap/speed-rate-cmd-mps2 </property>
  <property value="0"> ap/ramp-start-sec </property>
  <property value="300"> ap/altitude-cmd-m </property>
  <property value="50"> ap/limit/bank-deg </property>
  <property value="30"> ap/limit/pitch-deg </property>
  <!-- The airspeed reference's bounds; the flight code sets them to the airframe's level-trim range
       (airframe.json's level_trim_range) at every start. -->
  <property value="18"> ap/limit/speed-min-mps </property>
  <property value="35"> ap/limit/speed-max-mps </property>

  <!-- Integrator triggers: -1 resets the integrators while disengaged, +1 holds them while their
       command saturates (JSBSim's pid trigger). They read the commands of the frame before
       (computed further down). Anti-windup is no part of the linear design, so they run at half
       rate: a hold starts or ends at most one frame later. -->
  <channel name="integrator triggers" execrate="2">
    <fcs_function name="ap/trigger/lateral">
      <function>
        <ifthen>
          <lt> <property> ap/engage </property> <value> 0.5 </value> </lt>
          <value> -1 </value>
          <or>
            <!-- hold while the aircraft rolls: a roll is the bank feed-forward's work, and the path's
                 a_y lags it while the lift builds (the integral would wind up on that lag) -->
            <gt> <abs> <property> velocities/p-rad_sec </property> </abs> <property> ap/gain/ay-hold-roll-rate </property> </gt>
            <!-- and while the bank command is clipped and the error would drive it further in -->
            <and>
              <gt> <abs> <property> ap/bank-cmd-raw-rad </property> </abs>
                   <toradians> <property> ap/limit/bank-deg </property> </toradians> </gt>
              <gt>
                <product> <property> ap/ay-error </property> <property> ap/bank-cmd-raw-rad </property> </product>
                <value> 0 </value>
              </gt>
            </and>
          </or>
        </ifthen>
      </function>
    </fcs_function>
    <fcs_function name="ap/trigger/longitudinal">
      <function>
        <ifthen>
          <lt> <property> ap/engage </property> <value> 0.5 </value> </lt>
          <value> -1 </value>
          <or>
            <le> <property> ap/throttle-cmd-raw </property> <value> 0 </value> </le>
            <ge> <property> ap/throttle-cmd-raw </property> <value> 1 </value> </ge>
            <ge> <abs> <property> ap/elevator-cmd-raw </property> </abs> <value> 1 </value> </ge>
          </or>
        </ifthen>
      </function>
    </fcs_function>
    <fcs_function name="ap/trigger/sideslip">
      <function>
        <ifthen>
          <lt> <property> ap/engage </property> <value> 0.5 </value> </lt>
          <value> -1 </value>
          <ge> <abs> <property> ap/rudder-cmd-raw </property> </abs> <value> 1 </value> </ge>
        </ifthen>
      </function>
    </fcs_function>
  </channel>

  <!-- The a_y integral and its measurement at half rate (30 Hz at 60 Hz): the integral corrects
       slowly (crossover near 1 rad/s), the bank feed-forward below follows the command every frame,
       and the design models the integral's hold (harness/autopilot/design.py). At 10 Hz the flown
       a_y overshoots more than the design predicts. -->
  <channel name="lateral acceleration integral" execrate="2">
    <!-- Lateral acceleration of the ground track, positive to the right: the horizontal inertial
         acceleration perpendicular to the ground velocity, (v_N a_E - v_E a_N) / V_g. Gravity is
         vertical, so the horizontal acceleration is that of the specific force, g (Nx, Ny, -Nz) in
         body axes. The numerator is the vertical component of v x a, which a rotation keeps: with
         both vectors in body axes (v = u, v, w relative to the earth), it is d . (v x a) where
         d = (-sin theta, sin phi cos theta, cos phi cos theta) is the local down axis in body axes:
         g [sin theta (v Nz + w Ny) + cos theta (sin phi (w Nx + u Nz) + cos phi (u Ny - v Nx))].
         This is the path's a_y, the point mass's; the body's yaw rate times speed first swings
         against a roll-in (adverse yaw). -->
    <fcs_function name="ap/ay-mps2">
      <function>
        <quotient>
          <product>
            <value> 9.80665 </value>
            <sum>
              <product>
                <sin> <property> attitude/theta-rad </property> </sin>
                <sum>
                  <product> <property> velocities/v-fps </property> <property> accelerations/Nz </property> </product>
                  <product> <property> velocities/w-fps </property> <property> accelerations/Ny </property> </product>
                </sum>
              </product>
              <product>
                <cos> <property> attitude/theta-rad </property> </cos>
                <sum>
                  <product>
                    <sin> <property> attitude/phi-rad </property> </sin>
                    <sum>
                      <product> <property> velocities/w-fps </property> <property> accelerations/Nx </property> </product>
                      <product> <property> velocities/u-fps </property> <property> accelerations/Nz </property> </product>
                    </sum>
                  </product>
                  <product>
                    <cos> <property> attitude/phi-rad </property> </cos>
                    <difference>
                      <product> <property> velocities/u-fps </property> <property> accelerations/Ny </property> </product>
                      <product> <property> velocities/v-fps </property> <property> accelerations/Nx </property> </product>
                    </difference>
                  </product>
                </sum>
              </product>
            </sum>
          </product>
          <max> <property> velocities/vg-fps </property> <value> 1 </value> </max>
        </quotient>
      </function>
    </fcs_function>
    <!-- The integral corrects the a_y against a reference model of the command (a first-order lag
         with the feed-forward path's own equivalent lag, ap/gain/ay-ref-c1 = 1 / T_eq), not against
         the command itself: the lag every bank change has is no error to integrate. -->
    <lag_filter name="ap/ay-ref-mps2">
      <input> ap/ay-cmd-mps2 </input>
      <c1> ap/gain/ay-ref-c1 </c1>
    </lag_filter>
    <fcs_function name="ap/ay-error">
      <function> <difference> <property> ap/ay-ref-mps2 </property> <property> ap/ay-mps2 </property> </difference> </function>
    </fcs_function>
    <pid name="ap/ay-integral">
      <input> ap/ay-error </input>
      <kp> 0 </kp> <ki> ap/gain/ay-ki </ki> <kd> 0 </kd>
      <trigger> ap/trigger/lateral </trigger>
    </pid>
  </channel>

  <channel name="lateral">
    <!-- Bank command: coordinated-turn feed-forward atan(a_y / g) plus the integral correction. -->
    <fcs_function name="ap/bank-cmd-raw-rad">
      <function>
        <sum>
          <atan> <quotient> <property> ap/ay-cmd-mps2 </property> <value> 9.80665 </value> </quotient> </atan>
          <property> ap/ay-integral </property>
        </sum>
      </function>
    </fcs_function>
    <!-- Roll attitude: da = kp (phi_c - phi) - kd p, phi_c the bank command within the bank limit. The
         design puts the law's zero kp / kd near the roll mode, so a large bank change saturates the
         aileron toward the target and brakes on the line phi_c - phi = (kd / kp) p. -->
    <fcs_function name="ap/aileron-cmd-raw">
      <function>
        <sum>
        <property> ap/aileron-test-bias </property>
        <difference>
          <product>
            <property> ap/gain/roll-kp </property>
            <difference>
              <max>
                <product> <value> -1 </value> <toradians> <property> ap/limit/bank-deg </property> </toradians> </product>
                <min> <property> ap/bank-cmd-raw-rad </property> <toradians> <property> ap/limit/bank-deg </property> </toradians> </min>
              </max>
              <property> attitude/phi-rad </property>
            </difference>
          </product>
          <product> <property> ap/gain/roll-kd </property> <property> velocities/p-rad_sec </property> </product>
        </difference>
        </sum>
      </function>
      <clipto> <min> -1 </min> <max> 1 </max> </clipto>
    </fcs_function>
    <lag_filter name="ap/aileron-servo">
      <input> ap/aileron-cmd-raw </input>
      <c1> 20.0 </c1>
    </lag_filter>
    <!-- The yaw rate that keeps the sideslip where it is: the roll about the velocity (p tan alpha)
         and the coordinated turn's (g / V) sin(phi) cos(theta) / cos(alpha) (beta' = 0 in the
         side-force equation without the aerodynamic side force). A yaw damper on r itself would
         resist both, and the roll would slip. -->
    <fcs_function name="ap/r-coordinated-rad_sec">
      <function>
        <sum>
          <product> <property> velocities/p-rad_sec </property> <tan> <property> aero/alpha-rad </property> </tan> </product>
          <quotient>
            <product> <value> 32.174 </value> <sin> <property> attitude/phi-rad </property> </sin>
                      <cos> <property> attitude/theta-rad </property> </cos> </product>
            <product> <max> <property> velocities/vt-fps </property> <value> 1 </value> </max>
                      <cos> <property> aero/alpha-rad </property> </cos> </product>
          </quotient>
        </sum>
      </function>
    </fcs_function>
    <!-- Sideslip held at zero: dr = -(k_beta beta + k_int int(beta) + k_r (r - r_coordinated) + k_da da_c),
         the last term the aileron-rudder interconnect against the aileron's and the roll rate's
         yaw (on the clipped aileron command, so that both servos move together). -->
    <pid name="ap/beta-integral">
      <input> aero/beta-rad </input>
      <kp> 0 </kp> <ki> 1 </ki> <kd> 0 </kd>
      <trigger> ap/trigger/sideslip </trigger>
    </pid>
    <fcs_function name="ap/rudder-cmd-raw">
      <function>
        <product>
          <value> -1 </value>
          <sum>
            <product> <property> ap/gain/yaw-k-beta </property> <property> aero/beta-rad </property> </product>
            <product> <property> ap/gain/yaw-k-int </property> <property> ap/beta-integral </property> </product>
            <product> <property> ap/gain/yaw-k-r </property>
                      <difference> <property> velocities/r-rad_sec </property> <property> ap/r-coordinated-rad_sec </property> </difference> </product>
            <product> <property> ap/gain/yaw-k-da </property> <property> ap/aileron-cmd-raw </property> </product>
          </sum>
        </product>
      </function>
      <clipto> <min> -1 </min> <max> 1 </max> </clipto>
    </fcs_function>
    <lag_filter name="ap/rudder-servo">
      <input> ap/rudder-cmd-raw </input>
      <c1> 20.0 </c1>
    </lag_filter>
  </channel>

  <channel name="longitudinal">
    <!-- Airspeed reference: the speed command ramped at the a_x command, within the speed limits.
         (The feed-forward tables in autopilot-gains.xml look it up in ft/s.) -->
    <fcs_function name="ap/speed-ref-mps">
      <function>
        <max>
          <property> ap/limit/speed-min-mps </property>
          <min>
            <property> ap/limit/speed-max-mps </property>
            <sum>
              <property> ap/speed-cmd-mps </property>
              <product>
                <property> ap/speed-rate-cmd-mps2 </property>
                <difference> <property> simulation/sim-time-sec </property> <property> ap/ramp-start-sec </property> </difference>
              </product>
            </sum>
          </min>
        </max>
      </function>
    </fcs_function>
    <fcs_function name="ap/speed-error">
      <function>
        <difference>
          <product> <property> velocities/vt-fps </property> <value> 0.3048 </value> </product>
          <property> ap/speed-ref-mps </property>
        </difference>
      </function>
    </fcs_function>
    <fcs_function name="ap/altitude-error">
      <function>
        <difference>
          <product> <property> position/h-sl-ft </property> <value> 0.3048 </value> </product>
          <property> ap/altitude-cmd-m </property>
        </difference>
      </function>
    </fcs_function>
    <!-- The body pitch rate of a level coordinated turn at this bank, Omega sin(phi) cos(theta) with
         Omega = g tan(phi) / V: the pitch-rate terms damp departures from it (damping q itself
         would push the nose down in every turn, the lift short by a degree of alpha). -->
    <fcs_function name="ap/q-turn-rad_sec">
      <function>
        <product>
          <quotient> <value> 32.174 </value> <max> <property> velocities/vt-fps </property> <value> 1 </value> </max> </quotient>
          <sin> <property> attitude/phi-rad </property> </sin>
          <tan> <property> attitude/phi-rad </property> </tan>
          <cos> <property> attitude/theta-rad </property> </cos>
        </product>
      </function>
    </fcs_function>
    <pid name="ap/speed-integral">
      <input> ap/speed-error </input>
      <kp> 0 </kp> <ki> 1 </ki> <kd> 0 </kd>
      <trigger> ap/trigger/longitudinal </trigger>
    </pid>
    <pid name="ap/altitude-integral">
      <input> ap/altitude-error </input>
      <kp> 0 </kp> <ki> 1 </ki> <kd> 0 </kd>
      <trigger> ap/trigger/longitudinal </trigger>
    </pid>
    <!-- Coupled speed/altitude law (LQR servo, TECS-like): u = u_ff - K x, the angle-of-attack and
         pitch errors taken from the feed-forward's trim values. -->
    <fcs_function name="ap/throttle-cmd-raw">
      <function>
        <difference>
          <sum>
            <property> ap/ff/throttle </property>
            <product> <property> ap/ff/throttle-per-ax </property> <property> ap/speed-rate-cmd-mps2 </property> </product>
          </sum>
          <sum>
            <product> <property> ap/gain/throttle-speed </property> <property> ap/speed-error </property> </product>
            <product> <property> ap/gain/throttle-alpha </property>
                      <difference> <property> aero/alpha-rad </property> <property> ap/ff/alpha-rad </property> </difference> </product>
            <product> <property> ap/gain/throttle-theta </property>
                      <difference> <property> attitude/theta-rad </property> <property> ap/ff/theta-rad </property> </difference> </product>
            <product> <property> ap/gain/throttle-q </property>
                      <difference> <property> velocities/q-rad_sec </property> <property> ap/q-turn-rad_sec </property> </difference> </product>
            <product> <property> ap/gain/throttle-altitude </property> <property> ap/altitude-error </property> </product>
            <product> <property> ap/gain/throttle-speed-integral </property> <property> ap/speed-integral </property> </product>
            <product> <property> ap/gain/throttle-altitude-integral </property> <property> ap/altitude-integral </property> </product>
          </sum>
        </difference>
      </function>
      <clipto> <min> 0 </min> <max> 1 </max> </clipto>
    </fcs_function>
    <fcs_function name="ap/elevator-cmd-raw">
      <function>
        <difference>
          <property> ap/ff/elevator </property>
          <sum>
            <product> <property> ap/gain/elevator-speed </property> <property> ap/speed-error </property> </product>
            <product> <property> ap/gain/elevator-alpha </property>
                      <difference> <property> aero/alpha-rad </property> <property> ap/ff/alpha-rad </property> </difference> </product>
            <product> <property> ap/gain/elevator-theta </property>
                      <difference> <property> attitude/theta-rad </property> <property> ap/ff/theta-rad </property> </difference> </product>
            <product> <property> ap/gain/elevator-q </property>
                      <difference> <property> velocities/q-rad_sec </property> <property> ap/q-turn-rad_sec </property> </difference> </product>
            <product> <property> ap/gain/elevator-altitude </property> <property> ap/altitude-error </property> </product>
            <product> <property> ap/gain/elevator-speed-integral </property> <property> ap/speed-integral </property> </product>
            <product> <property> ap/gain/elevator-altitude-integral </property> <property> ap/altitude-integral </property> </product>
          </sum>
        </difference>
      </function>
      <clipto> <min> -1 </min> <max> 1 </max> </clipto>
    </fcs_function>
    <lag_filter name="ap/throttle-servo">
      <input> ap/throttle-cmd-raw </input>
      <c1> 20.0 </c1>
    </lag_filter>
    <lag_filter name="ap/elevator-servo">
      <input> ap/elevator-cmd-raw </input>
      <c1> 20.0 </c1>
    </lag_filter>
  </channel>
</system>
