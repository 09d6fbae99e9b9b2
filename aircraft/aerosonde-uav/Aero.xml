<?xml version="1.0"?>
<!--
  Aerosonde coefficient set of Beard & McLain (2012), in JSBSim form (SOURCES.md). Stability
  derivatives per radian; rates non-dimensionalised with c/(2V) and b/(2V). The lift curve is linear
  (C_L0 0.23, C_La 5.61) up to a stall at 12 deg (C_Lmax 1.40, a value typical of small UAV airfoils
  at these Reynolds numbers; Beard & McLain's sigmoid stalls at 27 deg) and falls after it. Drag is a
  polar: C_D0 0.043 + C_L^2 / (pi e AR), e 0.9, AR 15.2, plus a post-stall rise.
-->
<aerodynamics>
  <function name="aero/cl-alpha">
    <description> lift coefficient from angle of attack, with stall </description>
    <table>
      <independentVar lookup="row"> aero/alpha-rad </independentVar>
      <tableData>
        -0.50  -0.60
        -0.30  -0.75
        -0.2094 -0.9448
         0.2094  1.4048
         0.2618  1.15
         0.35    0.95
         0.60    0.90
      </tableData>
    </table>
  </function>
  <function name="aero/cd-stall">
    <description> drag rise beyond the stall </description>
    <table>
      <independentVar lookup="row"> aero/alpha-rad </independentVar>
      <tableData>
        -0.50  0.50
        -0.2094 0.0
         0.2094 0.0
         0.35   0.25
         0.60   0.60
      </tableData>
    </table>
  </function>

  <axis name="LIFT">
      <function name="aero/coefficient/CL_alpha">
        <description> lift from alpha (table) </description>
        <product>
          <property> aero/qbar-psf </property>
          <property> metrics/Sw-sqft </property>
          <property> aero/cl-alpha </property>
        </product>
      </function>
      <function name="aero/coefficient/CL_q">
        <description> lift from pitch rate, C_Lq 7.95 </description>
        <product>
          <property> aero/qbar-psf </property>
          <property> metrics/Sw-sqft </property>
          <property> aero/ci2vel </property>
          <property> velocities/q-aero-rad_sec </property>
          <value> 7.95 </value>
        </product>
      </function>
      <function name="aero/coefficient/CL_de">
        <description> lift from elevator, C_Lde 0.13 </description>
        <product>
          <property> aero/qbar-psf </property>
          <property> metrics/Sw-sqft </property>
          <property> fcs/elevator-pos-rad </property>
          <value> 0.13 </value>
        </product>
      </function>
  </axis>

  <axis name="DRAG">
      <function name="aero/coefficient/CD_0">
        <description> parasite drag, C_D0 0.043 </description>
        <product>
          <property> aero/qbar-psf </property>
          <property> metrics/Sw-sqft </property>
          <value> 0.043 </value>
        </product>
      </function>
      <function name="aero/coefficient/CD_induced">
        <description> induced drag, C_L^2 / (pi e AR), e 0.9, AR 15.245 </description>
        <product>
          <property> aero/qbar-psf </property>
          <property> metrics/Sw-sqft </property>
          <pow> <property> aero/cl-alpha </property> <value> 2.0 </value> </pow>
          <value> 0.02320 </value>
        </product>
      </function>
      <function name="aero/coefficient/CD_stall">
        <description> post-stall drag rise </description>
        <product>
          <property> aero/qbar-psf </property>
          <property> metrics/Sw-sqft </property>
          <property> aero/cd-stall </property>
        </product>
      </function>
      <function name="aero/coefficient/CD_de">
        <description> elevator drag, C_Dde 0.0135 per rad (absolute deflection) </description>
        <product>
          <property> aero/qbar-psf </property>
          <property> metrics/Sw-sqft </property>
          <abs> <property> fcs/elevator-pos-rad </property> </abs>
          <value> 0.0135 </value>
        </product>
      </function>
      <function name="aero/coefficient/CD_beta">
        <description> sideslip drag (keeps trim with sideslip honest) </description>
        <product>
          <property> aero/qbar-psf </property>
          <property> metrics/Sw-sqft </property>
          <abs> <property> aero/beta-rad </property> </abs>
          <value> 0.10 </value>
        </product>
      </function>
  </axis>

  <axis name="SIDE">
      <function name="aero/coefficient/CY_beta">
        <description> side force from sideslip, C_Yb -0.98 </description>
        <product>
          <property> aero/qbar-psf </property>
          <property> metrics/Sw-sqft </property>
          <property> aero/beta-rad </property>
          <value> -0.98 </value>
        </product>
      </function>
      <function name="aero/coefficient/CY_dr">
        <description> side force from rudder, C_Ydr 0.19 </description>
        <product>
          <property> aero/qbar-psf </property>
          <property> metrics/Sw-sqft </property>
          <property> fcs/rudder-pos-rad </property>
          <value> 0.19 </value>
        </product>
      </function>
      <function name="aero/coefficient/CY_da">
        <description> side force from aileron, C_Yda 0.075 </description>
        <product>
          <property> aero/qbar-psf </property>
          <property> metrics/Sw-sqft </property>
          <property> fcs/aileron-pos-rad </property>
          <value> 0.075 </value>
        </product>
      </function>
  </axis>

  <axis name="ROLL">
      <function name="aero/coefficient/Cl_beta">
        <description> dihedral effect, C_lb -0.13 </description>
        <product>
          <property> aero/qbar-psf </property>
          <property> metrics/Sw-sqft </property>
          <property> metrics/bw-ft </property>
          <property> aero/beta-rad </property>
          <value> -0.13 </value>
        </product>
      </function>
      <function name="aero/coefficient/Cl_p">
        <description> roll damping, C_lp -0.51 </description>
        <product>
          <property> aero/qbar-psf </property>
          <property> metrics/Sw-sqft </property>
          <property> metrics/bw-ft </property>
          <property> aero/bi2vel </property>
          <property> velocities/p-aero-rad_sec </property>
          <value> -0.51 </value>
        </product>
      </function>
      <function name="aero/coefficient/Cl_r">
        <description> roll from yaw rate, C_lr 0.25 </description>
        <product>
          <property> aero/qbar-psf </property>
          <property> metrics/Sw-sqft </property>
          <property> metrics/bw-ft </property>
          <property> aero/bi2vel </property>
          <property> velocities/r-aero-rad_sec </property>
          <value> 0.25 </value>
        </product>
      </function>
      <function name="aero/coefficient/Cl_da">
        <description> aileron power, C_lda 0.17 </description>
        <product>
          <property> aero/qbar-psf </property>
          <property> metrics/Sw-sqft </property>
          <property> metrics/bw-ft </property>
          <property> fcs/aileron-pos-rad </property>
          <value> 0.17 </value>
        </product>
      </function>
      <function name="aero/coefficient/Cl_dr">
        <description> roll from rudder, C_ldr 0.0024 </description>
        <product>
          <property> aero/qbar-psf </property>
          <property> metrics/Sw-sqft </property>
          <property> metrics/bw-ft </property>
          <property> fcs/rudder-pos-rad </property>
          <value> 0.0024 </value>
        </product>
      </function>
  </axis>

  <axis name="PITCH">
      <function name="aero/coefficient/Cm_0">
        <description> zero-alpha moment, C_m0 0.135 (published 0.0135; see SOURCES.md) </description>
        <product>
          <property> aero/qbar-psf </property>
          <property> metrics/Sw-sqft </property>
          <property> metrics/cbarw-ft </property>
          <value> 0.135 </value>
        </product>
      </function>
      <function name="aero/coefficient/Cm_alpha">
        <description> static stability, C_ma -2.74 </description>
        <product>
          <property> aero/qbar-psf </property>
          <property> metrics/Sw-sqft </property>
          <property> metrics/cbarw-ft </property>
          <property> aero/alpha-rad </property>
          <value> -2.74 </value>
        </product>
      </function>
      <function name="aero/coefficient/Cm_q">
        <description> pitch damping, C_mq -38.21 </description>
        <product>
          <property> aero/qbar-psf </property>
          <property> metrics/Sw-sqft </property>
          <property> metrics/cbarw-ft </property>
          <property> aero/ci2vel </property>
          <property> velocities/q-aero-rad_sec </property>
          <value> -38.21 </value>
        </product>
      </function>
      <function name="aero/coefficient/Cm_de">
        <description> elevator power, C_mde -0.99 </description>
        <product>
          <property> aero/qbar-psf </property>
          <property> metrics/Sw-sqft </property>
          <property> metrics/cbarw-ft </property>
          <property> fcs/elevator-pos-rad </property>
          <value> -0.99 </value>
        </product>
      </function>
  </axis>

  <axis name="YAW">
      <function name="aero/coefficient/Cn_beta">
        <description> weathercock stability, C_nb 0.073 </description>
        <product>
          <property> aero/qbar-psf </property>
          <property> metrics/Sw-sqft </property>
          <property> metrics/bw-ft </property>
          <property> aero/beta-rad </property>
          <value> 0.073 </value>
        </product>
      </function>
      <function name="aero/coefficient/Cn_p">
        <description> adverse yaw from roll rate, C_np -0.069 </description>
        <product>
          <property> aero/qbar-psf </property>
          <property> metrics/Sw-sqft </property>
          <property> metrics/bw-ft </property>
          <property> aero/bi2vel </property>
          <property> velocities/p-aero-rad_sec </property>
          <value> -0.069 </value>
        </product>
      </function>
      <function name="aero/coefficient/Cn_r">
        <description> yaw damping, C_nr -0.095 </description>
        <product>
          <property> aero/qbar-psf </property>
          <property> metrics/Sw-sqft </property>
          <property> metrics/bw-ft </property>
          <property> aero/bi2vel </property>
          <property> velocities/r-aero-rad_sec </property>
          <value> -0.095 </value>
        </product>
      </function>
      <function name="aero/coefficient/Cn_da">
        <description> adverse yaw from aileron, C_nda -0.011 </description>
        <product>
          <property> aero/qbar-psf </property>
          <property> metrics/Sw-sqft </property>
          <property> metrics/bw-ft </property>
          <property> fcs/aileron-pos-rad </property>
          <value> -0.011 </value>
        </product>
      </function>
      <function name="aero/coefficient/Cn_dr">
        <description> rudder power, C_ndr -0.069 </description>
        <product>
          <property> aero/qbar-psf </property>
          <property> metrics/Sw-sqft </property>
          <property> metrics/bw-ft </property>
          <property> fcs/rudder-pos-rad </property>
          <value> -0.069 </value>
        </product>
      </function>
  </axis>
</aerodynamics>
