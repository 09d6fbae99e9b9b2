<?xml version="1.0"?>
<!-- Written by `harness autopilot design aircraft aerosonde-uav speeds 20,24,28,32` from python-control designs on JSBSim's linearisation; do not edit.
     Gains scheduled on true airspeed (breakpoints in ft/s = 20, 24, 28, 32 m/s). -->
<system name="autopilot-gains">
  <!-- The schedule moves with airspeed only: evaluated once per 0.5 s decision at 60 Hz. -->
  <channel name="gain schedule" execrate="30">
    <fcs_function name="ap/gain/roll-kp">
      <function>
        <table>
          <independentVar lookup="row">velocities/vt-fps</independentVar>
          <tableData>
               65.6168   6.4913211
               78.7402   5.693767
               91.8635   5.1213474
              104.9869   4.6661661
          </tableData>
        </table>
      </function>
    </fcs_function>
    <fcs_function name="ap/gain/roll-kd">
      <function>
        <table>
          <independentVar lookup="row">velocities/vt-fps</independentVar>
          <tableData>
               65.6168   0.64624835
               78.7402   0.52298397
               91.8635   0.442225
              104.9869   0.38366312
          </tableData>
        </table>
      </function>
    </fcs_function>
    <fcs_function name="ap/gain/yaw-k-beta">
      <function>
        <table>
          <independentVar lookup="row">velocities/vt-fps</independentVar>
          <tableData>
               65.6168   3.8006718
               78.7402   2.9080487
               91.8635   2.1943432
              104.9869   1.6270543
          </tableData>
        </table>
      </function>
    </fcs_function>
    <fcs_function name="ap/gain/yaw-k-int">
      <function>
        <table>
          <independentVar lookup="row">velocities/vt-fps</independentVar>
          <tableData>
               65.6168   5.2200965
               78.7402   4.4117868
               91.8635   3.7286404
              104.9869   3.1512763
          </tableData>
        </table>
      </function>
    </fcs_function>
    <fcs_function name="ap/gain/yaw-k-r">
      <function>
        <table>
          <independentVar lookup="row">velocities/vt-fps</independentVar>
          <tableData>
               65.6168  -1.2513768
               78.7402  -0.98167997
               91.8635  -0.78222372
              104.9869  -0.62822183
          </tableData>
        </table>
      </function>
    </fcs_function>
    <fcs_function name="ap/gain/yaw-k-da">
      <function>
        <table>
          <independentVar lookup="row">velocities/vt-fps</independentVar>
          <tableData>
               65.6168   0.75
               78.7402   0.6
               91.8635   0.55
              104.9869   0.5
          </tableData>
        </table>
      </function>
    </fcs_function>
    <fcs_function name="ap/gain/ay-ki">
      <function>
        <table>
          <independentVar lookup="row">velocities/vt-fps</independentVar>
          <tableData>
               65.6168   0.10123983
               78.7402   0.10175451
               91.8635   0.10213097
              104.9869   0.10239918
          </tableData>
        </table>
      </function>
    </fcs_function>
    <fcs_function name="ap/gain/ay-ref-c1">
      <function>
        <table>
          <independentVar lookup="row">velocities/vt-fps</independentVar>
          <tableData>
               65.6168   4.2993277
               78.7402   4.5315452
               91.8635   4.6386963
              104.9869   4.6822296
          </tableData>
        </table>
      </function>
    </fcs_function>
    <fcs_function name="ap/gain/ay-hold-roll-rate">
      <function>
        <table>
          <independentVar lookup="row">velocities/vt-fps</independentVar>
          <tableData>
               65.6168   1
               78.7402   1
               91.8635   1
              104.9869   1
          </tableData>
        </table>
      </function>
    </fcs_function>
    <fcs_function name="ap/gain/turn-lead-s">
      <function>
        <table>
          <independentVar lookup="row">velocities/vt-fps</independentVar>
          <tableData>
               65.6168   0.2
               78.7402   0.2
               91.8635   0.2
              104.9869   0.2
          </tableData>
        </table>
      </function>
    </fcs_function>
    <fcs_function name="ap/gain/throttle-speed">
      <function>
        <table>
          <independentVar lookup="row">velocities/vt-fps</independentVar>
          <tableData>
               65.6168   0.72839104
               78.7402   0.72687637
               91.8635   0.72699466
              104.9869   0.72957697
          </tableData>
        </table>
      </function>
    </fcs_function>
    <fcs_function name="ap/gain/throttle-alpha">
      <function>
        <table>
          <independentVar lookup="row">velocities/vt-fps</independentVar>
          <tableData>
               65.6168  -1.8488897
               78.7402  -0.66362838
               91.8635   0.080536334
              104.9869   0.32663158
          </tableData>
        </table>
      </function>
    </fcs_function>
    <fcs_function name="ap/gain/throttle-theta">
      <function>
        <table>
          <independentVar lookup="row">velocities/vt-fps</independentVar>
          <tableData>
               65.6168   1.9425771
               78.7402   0.52960766
               91.8635  -0.35713051
              104.9869  -0.65157142
          </tableData>
        </table>
      </function>
    </fcs_function>
    <fcs_function name="ap/gain/throttle-q">
      <function>
        <table>
          <independentVar lookup="row">velocities/vt-fps</independentVar>
          <tableData>
               65.6168   0.084261069
               78.7402   0.018345578
               91.8635  -0.012218545
              104.9869  -0.018584743
          </tableData>
        </table>
      </function>
    </fcs_function>
    <fcs_function name="ap/gain/throttle-altitude">
      <function>
        <table>
          <independentVar lookup="row">velocities/vt-fps</independentVar>
          <tableData>
               65.6168   0.21605427
               78.7402   0.14863394
               91.8635   0.11523305
              104.9869   0.10603074
          </tableData>
        </table>
      </function>
    </fcs_function>
    <fcs_function name="ap/gain/throttle-speed-integral">
      <function>
        <table>
          <independentVar lookup="row">velocities/vt-fps</independentVar>
          <tableData>
               65.6168   0.27596269
               78.7402   0.28842829
               91.8635   0.29298317
              104.9869   0.29413565
          </tableData>
        </table>
      </function>
    </fcs_function>
    <fcs_function name="ap/gain/throttle-altitude-integral">
      <function>
        <table>
          <independentVar lookup="row">velocities/vt-fps</independentVar>
          <tableData>
               65.6168   0.058831525
               78.7402   0.041258702
               91.8635   0.032252376
              104.9869   0.029513631
          </tableData>
        </table>
      </function>
    </fcs_function>
    <fcs_function name="ap/gain/elevator-speed">
      <function>
        <table>
          <independentVar lookup="row">velocities/vt-fps</independentVar>
          <tableData>
               65.6168  -0.0052430968
               78.7402   0.0035941651
               91.8635   0.010149527
              104.9869   0.01752222
          </tableData>
        </table>
      </function>
    </fcs_function>
    <fcs_function name="ap/gain/elevator-alpha">
      <function>
        <table>
          <independentVar lookup="row">velocities/vt-fps</independentVar>
          <tableData>
               65.6168   3.6729779
               78.7402   3.8054791
               91.8635   3.8789152
              104.9869   3.9333929
          </tableData>
        </table>
      </function>
    </fcs_function>
    <fcs_function name="ap/gain/elevator-theta">
      <function>
        <table>
          <independentVar lookup="row">velocities/vt-fps</independentVar>
          <tableData>
               65.6168  -4.3334355
               78.7402  -4.4341812
               91.8635  -4.4537851
              104.9869  -4.4469103
          </tableData>
        </table>
      </function>
    </fcs_function>
    <fcs_function name="ap/gain/elevator-q">
      <function>
        <table>
          <independentVar lookup="row">velocities/vt-fps</independentVar>
          <tableData>
               65.6168  -0.39246559
               78.7402  -0.3945267
               91.8635  -0.39887215
              104.9869  -0.40496906
          </tableData>
        </table>
      </function>
    </fcs_function>
    <fcs_function name="ap/gain/elevator-altitude">
      <function>
        <table>
          <independentVar lookup="row">velocities/vt-fps</independentVar>
          <tableData>
               65.6168  -0.165997
               78.7402  -0.16333184
               91.8635  -0.15787741
              104.9869  -0.15218777
          </tableData>
        </table>
      </function>
    </fcs_function>
    <fcs_function name="ap/gain/elevator-speed-integral">
      <function>
        <table>
          <independentVar lookup="row">velocities/vt-fps</independentVar>
          <tableData>
               65.6168   0.039221016
               78.7402   0.027505802
               91.8635   0.021501584
              104.9869   0.019675754
          </tableData>
        </table>
      </function>
    </fcs_function>
    <fcs_function name="ap/gain/elevator-altitude-integral">
      <function>
        <table>
          <independentVar lookup="row">velocities/vt-fps</independentVar>
          <tableData>
               65.6168  -0.045993782
               78.7402  -0.048071382
               91.8635  -0.048830528
              104.9869  -0.049022609
          </tableData>
        </table>
      </function>
    </fcs_function>
  </channel>
  <!-- The trim tables at 5 Hz at 60 Hz (the speed reference moves slowly); the turn compensation
       on them every frame, in the next channel. -->
  <channel name="feed-forward" execrate="12">
    <!-- The tables look up the airspeed reference (autopilot.xml) in ft/s. -->
    <fcs_function name="ap/speed-ref-fps">
      <function> <quotient> <property> ap/speed-ref-mps </property> <value> 0.3048 </value> </quotient> </function>
    </fcs_function>
    <fcs_function name="ap/ff/throttle-level">
      <function>
        <table>
          <independentVar lookup="row">ap/speed-ref-fps</independentVar>
          <tableData>
               59.0551   0.21977417
               65.6168   0.24283967
               72.1785   0.27691877
               78.7402   0.32155174
               85.3018   0.37885801
               91.8635   0.45595991
               98.4252   0.55182974
              104.9869   0.66872318
              111.5486   0.80837613
              114.8294   0.88909837
          </tableData>
        </table>
      </function>
    </fcs_function>
    <fcs_function name="ap/ff/throttle-per-load">
      <function>
        <table>
          <independentVar lookup="row">ap/speed-ref-fps</independentVar>
          <tableData>
               59.0551   0.23755922
               65.6168   0.21278805
               72.1785   0.18957482
               78.7402   0.1730237
               85.3018   0.15715943
               91.8635   0.1249675
               98.4252   0.089775625
              104.9869   0.057216784
              111.5486   0.049627492
              114.8294   0.046191142
          </tableData>
        </table>
      </function>
    </fcs_function>
    <fcs_function name="ap/ff/elevator-level">
      <function>
        <table>
          <independentVar lookup="row">ap/speed-ref-fps</independentVar>
          <tableData>
               59.0551  -0.60479538
               65.6168  -0.37730178
               72.1785  -0.20682255
               78.7402  -0.076837805
               85.3018   0.024466641
               91.8635   0.10497011
               98.4252   0.16994744
              104.9869   0.22313828
              111.5486   0.26722113
              114.8294   0.28648482
          </tableData>
        </table>
      </function>
    </fcs_function>
    <fcs_function name="ap/ff/elevator-per-load">
      <function>
        <table>
          <independentVar lookup="row">ap/speed-ref-fps</independentVar>
          <tableData>
               59.0551  -1.638982
               65.6168  -1.3114081
               72.1785  -1.0877737
               78.7402  -0.91618999
               85.3018  -0.78186866
               91.8635  -0.67499399
               98.4252  -0.58848077
              104.9869  -0.51748598
              111.5486  -0.45849089
              114.8294  -0.43269882
          </tableData>
        </table>
      </function>
    </fcs_function>
    <fcs_function name="ap/ff/alpha-rad-level">
      <function>
        <table>
          <independentVar lookup="row">ap/speed-ref-fps</independentVar>
          <tableData>
               59.0551   0.14447726
               65.6168   0.10840765
               72.1785   0.081590994
               78.7402   0.061144425
               85.3018   0.045209414
               91.8635   0.032546446
               98.4252   0.022325767
              104.9869   0.013959108
              111.5486   0.0070251296
              114.8294   0.0039950716
          </tableData>
        </table>
      </function>
    </fcs_function>
    <fcs_function name="ap/ff/alpha-rad-per-load">
      <function>
        <table>
          <independentVar lookup="row">ap/speed-ref-fps</independentVar>
          <tableData>
               59.0551   0.18607305
               65.6168   0.15159774
               72.1785   0.12591856
               78.7402   0.10614246
               85.3018   0.090624792
               91.8635   0.078265144
               98.4252   0.068248396
              104.9869   0.060021109
              111.5486   0.053178526
              114.8294   0.050186662
          </tableData>
        </table>
      </function>
    </fcs_function>
    <fcs_function name="ap/ff/theta-rad-level">
      <function>
        <table>
          <independentVar lookup="row">ap/speed-ref-fps</independentVar>
          <tableData>
               59.0551   0.14444298
               65.6168   0.10848306
               72.1785   0.081755448
               78.7402   0.061365015
               85.3018   0.045469641
               91.8635   0.032838418
               98.4252   0.022643857
              104.9869   0.01429905
              111.5486   0.0073827798
              114.8294   0.0043605938
          </tableData>
        </table>
      </function>
    </fcs_function>
    <fcs_function name="ap/ff/theta-rad-per-load">
      <function>
        <table>
          <independentVar lookup="row">ap/speed-ref-fps</independentVar>
          <tableData>
               59.0551  -0.017016719
               65.6168  -0.00033460348
               72.1785   0.0090807996
               78.7402   0.014859362
               85.3018   0.018616025
               91.8635   0.02120397
               98.4252   0.023055732
              104.9869   0.024436236
              111.5486   0.02550294
              114.8294   0.025951021
          </tableData>
        </table>
      </function>
    </fcs_function>
    <fcs_function name="ap/ff/throttle-per-ax">
      <function>
        <table>
          <independentVar lookup="row">ap/speed-ref-fps</independentVar>
          <tableData>
               59.0551   0.31760794
               65.6168   0.33196225
               72.1785   0.34854261
               78.7402   0.36736886
               85.3018   0.38864912
               91.8635   0.41273643
               98.4252   0.44012883
              104.9869   0.47149514
              111.5486   0.5077272
              114.8294   0.52802756
          </tableData>
        </table>
      </function>
    </fcs_function>
  </channel>
  <!-- Turn compensation, every frame:
       value(V, n) = level(V) + per_load(V) (1 / cos(phi_lead) - 1),
       phi_lead = phi + ap/gain/turn-lead-s p, so that the lift builds with the bank, not after it
       (at 5 Hz the path's a_y lagged the bank by up to 0.2 s more). -->
  <channel name="turn compensation">
    <fcs_function name="ap/ff/throttle">
      <function>
        <sum>
          <property> ap/ff/throttle-level </property>
          <product>
            <property> ap/ff/throttle-per-load </property>
            <difference>
              <quotient> <value> 1 </value> <cos> <sum> <property> attitude/phi-rad </property> <product> <property> ap/gain/turn-lead-s </property> <property> velocities/p-rad_sec </property> </product> </sum> </cos> </quotient>
              <value> 1 </value>
            </difference>
          </product>
        </sum>
      </function>
    </fcs_function>
    <fcs_function name="ap/ff/elevator">
      <function>
        <sum>
          <property> ap/ff/elevator-level </property>
          <product>
            <property> ap/ff/elevator-per-load </property>
            <difference>
              <quotient> <value> 1 </value> <cos> <sum> <property> attitude/phi-rad </property> <product> <property> ap/gain/turn-lead-s </property> <property> velocities/p-rad_sec </property> </product> </sum> </cos> </quotient>
              <value> 1 </value>
            </difference>
          </product>
        </sum>
      </function>
    </fcs_function>
    <fcs_function name="ap/ff/alpha-rad">
      <function>
        <sum>
          <property> ap/ff/alpha-rad-level </property>
          <product>
            <property> ap/ff/alpha-rad-per-load </property>
            <difference>
              <quotient> <value> 1 </value> <cos> <sum> <property> attitude/phi-rad </property> <product> <property> ap/gain/turn-lead-s </property> <property> velocities/p-rad_sec </property> </product> </sum> </cos> </quotient>
              <value> 1 </value>
            </difference>
          </product>
        </sum>
      </function>
    </fcs_function>
    <fcs_function name="ap/ff/theta-rad">
      <function>
        <sum>
          <property> ap/ff/theta-rad-level </property>
          <product>
            <property> ap/ff/theta-rad-per-load </property>
            <difference>
              <quotient> <value> 1 </value> <cos> <sum> <property> attitude/phi-rad </property> <product> <property> ap/gain/turn-lead-s </property> <property> velocities/p-rad_sec </property> </product> </sum> </cos> </quotient>
              <value> 1 </value>
            </difference>
          </product>
        </sum>
      </function>
    </fcs_function>
  </channel>
</system>
