<?xml version="1.0"?>
<!--
  Aerosonde small UAV (13.5 kg, 2.9 m span) for uavbridge's 6-DOF SITL backend.

  Mass, inertia, geometry and every aerodynamic coefficient: R. W. Beard and T. W. McLain,
  "Small Unmanned Aircraft: Theory and Practice", Princeton University Press, 2012,
  Appendix E.2 (Aerosonde), with the book's nonlinear lift and drag (Eqs. 4.9-4.11):
    CL(a) = (1 - s(a)) (CL0 + CLa a) + s(a) 2 sign(a) sin^2(a) cos(a),
    s(a)  = (1 + e^(-M(a - a0)) + e^(M(a + a0))) / ((1 + e^(-M(a - a0))) (1 + e^(M(a + a0)))),
    CD(a) = CDp + (CL0 + CLa a)^2 / (pi e AR),
  with CL0 0.28, CLa 3.45, M 50, a0 0.4712, CDp 0.0437, e 0.9, AR = b^2/S, tabulated below
  (the tables are exact at their breakpoints; JSBSim interpolates linearly between them).
  Not from the book (it gives none): the gear (a small tricycle for the ground-start test),
  the surface limits and servo dynamics, and the propulsion (see Engines/aerosonde_motor.xml).
  The book's sign conventions hold: +elevator pitches nose down, +aileron rolls right,
  +rudder yaws nose left.
-->
<fdm_config name="aerosonde" version="2.0" release="BETA"
            xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
            xsi:noNamespaceSchemaLocation="http://jsbsim.sourceforge.net/JSBSim.xsd">
  <fileheader>
    <author>uavbridge</author>
    <description>Aerosonde UAV after Beard and McLain (2012), Appendix E.2</description>
    <reference refID="Beard2012" author="R. W. Beard, T. W. McLain"
               title="Small Unmanned Aircraft: Theory and Practice" date="2012"/>
  </fileheader>

  <metrics>
    <wingarea unit="M2"> 0.55 </wingarea>
    <wingspan unit="M"> 2.8956 </wingspan>
    <chord unit="M"> 0.18994 </chord>
    <location name="AERORP" unit="M"> <x> 0 </x> <y> 0 </y> <z> 0 </z> </location>
    <location name="EYEPOINT" unit="M"> <x> -0.3 </x> <y> 0 </y> <z> 0.05 </z> </location>
    <location name="VRP" unit="M"> <x> 0 </x> <y> 0 </y> <z> 0 </z> </location>
  </metrics>

  <mass_balance>
    <ixx unit="KG*M2"> 0.8244 </ixx>
    <iyy unit="KG*M2"> 1.135 </iyy>
    <izz unit="KG*M2"> 1.759 </izz>
    <ixz unit="KG*M2"> 0.1204 </ixz>
    <emptywt unit="KG"> 13.5 </emptywt>
    <location name="CG" unit="M"> <x> 0 </x> <y> 0 </y> <z> 0 </z> </location>
  </mass_balance>

  <ground_reactions>
    <contact type="BOGEY" name="NOSE">
      <location unit="M"> <x> -0.45 </x> <y> 0 </y> <z> -0.22 </z> </location>
      <static_friction> 0.8 </static_friction>
      <dynamic_friction> 0.5 </dynamic_friction>
      <rolling_friction> 0.03 </rolling_friction>
      <spring_coeff unit="N/M"> 3000 </spring_coeff>
      <damping_coeff unit="N/M/SEC"> 300 </damping_coeff>
      <max_steer unit="DEG"> 0 </max_steer>
      <brake_group> NONE </brake_group>
      <retractable> 0 </retractable>
    </contact>
    <contact type="BOGEY" name="LEFT_MAIN">
      <location unit="M"> <x> 0.03 </x> <y> -0.35 </y> <z> -0.25 </z> </location>
      <static_friction> 0.8 </static_friction>
      <dynamic_friction> 0.5 </dynamic_friction>
      <rolling_friction> 0.03 </rolling_friction>
      <spring_coeff unit="N/M"> 6000 </spring_coeff>
      <damping_coeff unit="N/M/SEC"> 500 </damping_coeff>
      <max_steer unit="DEG"> 0 </max_steer>
      <brake_group> NONE </brake_group>
      <retractable> 0 </retractable>
    </contact>
    <contact type="BOGEY" name="RIGHT_MAIN">
      <location unit="M"> <x> 0.03 </x> <y> 0.35 </y> <z> -0.25 </z> </location>
      <static_friction> 0.8 </static_friction>
      <dynamic_friction> 0.5 </dynamic_friction>
      <rolling_friction> 0.03 </rolling_friction>
      <spring_coeff unit="N/M"> 6000 </spring_coeff>
      <damping_coeff unit="N/M/SEC"> 500 </damping_coeff>
      <max_steer unit="DEG"> 0 </max_steer>
      <brake_group> NONE </brake_group>
      <retractable> 0 </retractable>
    </contact>
    <!-- Wing tips and tail: any contact here is a crash. -->
    <contact type="STRUCTURE" name="LEFT_TIP">
      <location unit="M"> <x> 0.05 </x> <y> -1.45 </y> <z> 0 </z> </location>
      <static_friction> 1 </static_friction> <dynamic_friction> 1 </dynamic_friction>
      <spring_coeff unit="N/M"> 20000 </spring_coeff> <damping_coeff unit="N/M/SEC"> 2000 </damping_coeff>
    </contact>
    <contact type="STRUCTURE" name="RIGHT_TIP">
      <location unit="M"> <x> 0.05 </x> <y> 1.45 </y> <z> 0 </z> </location>
      <static_friction> 1 </static_friction> <dynamic_friction> 1 </dynamic_friction>
      <spring_coeff unit="N/M"> 20000 </spring_coeff> <damping_coeff unit="N/M/SEC"> 2000 </damping_coeff>
    </contact>
    <contact type="STRUCTURE" name="TAIL">
      <location unit="M"> <x> 1.2 </x> <y> 0 </y> <z> 0 </z> </location>
      <static_friction> 1 </static_friction> <dynamic_friction> 1 </dynamic_friction>
      <spring_coeff unit="N/M"> 20000 </spring_coeff> <damping_coeff unit="N/M/SEC"> 2000 </damping_coeff>
    </contact>
  </ground_reactions>

  <propulsion>
    <engine file="aerosonde_motor">
      <!-- JSBSim's bundled APC 18x8E (measured APC PER3 data); Aerosonde flies a ~20 in prop. -->
      <thruster file="APC_18x8E">
        <location unit="M"> <x> -0.55 </x> <y> 0 </y> <z> 0 </z> </location>
        <orient unit="DEG"> <roll> 0 </roll> <pitch> 0 </pitch> <yaw> 0 </yaw> </orient>
        <sense> 1 </sense>
        <p_factor> 0 </p_factor>
      </thruster>
    </engine>
  </propulsion>

  <!-- Servos: normalized commands (-1..1) scaled to the surface limits, then a first-order
       lag (about 0.03 s) and a rate limit (a standard servo, ~0.1 s per 60 deg); the
       throttle ramps at most full scale per second. -->
  <flight_control name="aerosonde">
    <channel name="Throttle">
      <!-- an ESC's ramp: also keeps JSBSim's propeller from spinning up from rest in one
           step (its RPM integration is explicit, and a fixed-pitch prop at 0 RPM is stiff) -->
      <actuator name="fcs/throttle-servo">
        <input>fcs/throttle-cmd-norm</input>
        <rate_limit> 1.0 </rate_limit>
        <clipto> <min> 0 </min> <max> 1 </max> </clipto>
        <output>fcs/throttle-pos-norm</output>
      </actuator>
    </channel>
    <channel name="Pitch">
      <summer name="fcs/elevator-sum">
        <input>fcs/elevator-cmd-norm</input>
        <input>fcs/pitch-trim-cmd-norm</input>
        <clipto> <min> -1 </min> <max> 1 </max> </clipto>
      </summer>
      <aerosurface_scale name="fcs/elevator-scale">
        <input>fcs/elevator-sum</input>
        <range> <min> -0.4363 </min> <max> 0.4363 </max> </range>
      </aerosurface_scale>
      <actuator name="fcs/elevator-servo">
        <input>fcs/elevator-scale</input>
        <lag> 30 </lag>
        <rate_limit> 10 </rate_limit>
        <clipto> <min> -0.4363 </min> <max> 0.4363 </max> </clipto>
        <output>fcs/elevator-pos-rad</output>
      </actuator>
    </channel>
    <channel name="Roll">
      <summer name="fcs/aileron-sum">
        <input>fcs/aileron-cmd-norm</input>
        <input>fcs/roll-trim-cmd-norm</input>
        <clipto> <min> -1 </min> <max> 1 </max> </clipto>
      </summer>
      <aerosurface_scale name="fcs/aileron-scale">
        <input>fcs/aileron-sum</input>
        <range> <min> -0.3491 </min> <max> 0.3491 </max> </range>
      </aerosurface_scale>
      <actuator name="fcs/aileron-servo">
        <input>fcs/aileron-scale</input>
        <lag> 30 </lag>
        <rate_limit> 10 </rate_limit>
        <clipto> <min> -0.3491 </min> <max> 0.3491 </max> </clipto>
        <output>fcs/left-aileron-pos-rad</output>
      </actuator>
    </channel>
    <channel name="Yaw">
      <summer name="fcs/rudder-sum">
        <input>fcs/rudder-cmd-norm</input>
        <input>fcs/yaw-trim-cmd-norm</input>
        <clipto> <min> -1 </min> <max> 1 </max> </clipto>
      </summer>
      <aerosurface_scale name="fcs/rudder-scale">
        <input>fcs/rudder-sum</input>
        <range> <min> -0.3491 </min> <max> 0.3491 </max> </range>
      </aerosurface_scale>
      <actuator name="fcs/rudder-servo">
        <input>fcs/rudder-scale</input>
        <lag> 30 </lag>
        <rate_limit> 10 </rate_limit>
        <clipto> <min> -0.3491 </min> <max> 0.3491 </max> </clipto>
        <output>fcs/rudder-pos-rad</output>
      </actuator>
    </channel>
  </flight_control>

  <aerodynamics>
    <axis name="LIFT">
      <function name="aero/force/lift">
        <description>Lift: CL(alpha) + CL_de de (Beard and McLain Eq. 4.9)</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <sum>
            <table>
              <independentVar lookup="row">aero/alpha-rad</independentVar>
              <tableData>
             -1.5708  -0.0000
             -1.3963  -0.3368
             -1.2217  -0.6040
             -1.0472  -0.7500
             -0.8727  -0.7544
             -0.6981  -0.6330
             -0.5236  -0.5072
             -0.4887  -0.6884
             -0.4538  -1.0081
             -0.4189  -1.1064
             -0.3840  -1.0348
             -0.3491  -0.9227
             -0.3142  -0.8036
             -0.2793  -0.6834
             -0.2443  -0.5630
             -0.2094  -0.4426
             -0.1745  -0.3221
             -0.1571  -0.2619
             -0.1396  -0.2017
             -0.1222  -0.1415
             -0.1047  -0.0813
             -0.0873  -0.0211
             -0.0698   0.0391
             -0.0524   0.0994
             -0.0349   0.1596
             -0.0175   0.2198
              0.0000   0.2800
              0.0175   0.3402
              0.0349   0.4004
              0.0524   0.4606
              0.0698   0.5209
              0.0873   0.5811
              0.1047   0.6413
              0.1222   0.7015
              0.1396   0.7617
              0.1571   0.8219
              0.1745   0.8821
              0.1920   0.9424
              0.2094   1.0026
              0.2269   1.0628
              0.2443   1.1230
              0.2618   1.1832
              0.2793   1.2433
              0.2967   1.3035
              0.3142   1.3634
              0.3316   1.4229
              0.3491   1.4815
              0.3665   1.5376
              0.3840   1.5878
              0.4014   1.6239
              0.4189   1.6282
              0.4363   1.5677
              0.4538   1.4029
              0.4712   1.1358
              0.4887   0.8532
              0.5061   0.6508
              0.5236   0.5452
              0.5411   0.5047
              0.5585   0.4980
              0.5760   0.5069
              0.5934   0.5225
              0.6109   0.5407
              0.6283   0.5597
              0.6458   0.5788
              0.6632   0.5975
              0.6807   0.6156
              0.6981   0.6330
              0.8727   0.7544
              1.0472   0.7500
              1.2217   0.6040
              1.3963   0.3368
              1.5708   0.0000
              </tableData>
            </table>
            <product> <value> -0.36 </value> <property>fcs/elevator-pos-rad</property> </product>
          </sum>
        </product>
      </function>
    </axis>
    <axis name="DRAG">
      <function name="aero/force/drag">
        <description>Drag: CDp + induced (Beard and McLain Eq. 4.11); CD_de = 0</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <table>
            <independentVar lookup="row">aero/alpha-rad</independentVar>
            <tableData>
             -1.5708   0.6565
             -1.3963   0.5213
             -1.2217   0.4029
             -1.0472   0.3014
             -0.8727   0.2167
             -0.6981   0.1488
             -0.5236   0.0978
             -0.4887   0.0896
             -0.4538   0.0820
             -0.4189   0.0752
             -0.3840   0.0690
             -0.3491   0.0635
             -0.3142   0.0587
             -0.2793   0.0545
             -0.2443   0.0511
             -0.2094   0.0482
             -0.1745   0.0461
             -0.1571   0.0453
             -0.1396   0.0446
             -0.1222   0.0442
             -0.1047   0.0439
             -0.0873   0.0437
             -0.0698   0.0437
             -0.0524   0.0439
             -0.0349   0.0443
             -0.0175   0.0448
              0.0000   0.0455
              0.0175   0.0464
              0.0349   0.0474
              0.0524   0.0486
              0.0698   0.0500
              0.0873   0.0515
              0.1047   0.0532
              0.1222   0.0551
              0.1396   0.0572
              0.1571   0.0594
              0.1745   0.0618
              0.1920   0.0643
              0.2094   0.0670
              0.2269   0.0699
              0.2443   0.0730
              0.2618   0.0762
              0.2793   0.0796
              0.2967   0.0831
              0.3142   0.0869
              0.3316   0.0907
              0.3491   0.0948
              0.3665   0.0990
              0.3840   0.1034
              0.4014   0.1080
              0.4189   0.1127
              0.4363   0.1177
              0.4538   0.1227
              0.4712   0.1280
              0.4887   0.1334
              0.5061   0.1389
              0.5236   0.1447
              0.5411   0.1506
              0.5585   0.1567
              0.5760   0.1629
              0.5934   0.1694
              0.6109   0.1759
              0.6283   0.1827
              0.6458   0.1896
              0.6632   0.1967
              0.6807   0.2040
              0.6981   0.2114
              0.8727   0.2949
              1.0472   0.3953
              1.2217   0.5125
              1.3963   0.6465
              1.5708   0.7973
            </tableData>
          </table>
        </product>
      </function>
    </axis>
    <axis name="SIDE">
      <function name="aero/force/side">
        <description>Side force: CY_beta b + CY_dr dr (CY_0, CY_p, CY_r, CY_da are 0)</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <sum>
            <product> <value> -0.98 </value> <property>aero/beta-rad</property> </product>
            <product> <value> -0.17 </value> <property>fcs/rudder-pos-rad</property> </product>
          </sum>
        </product>
      </function>
    </axis>
    <axis name="ROLL">
      <function name="aero/moment/roll">
        <description>Roll: Cl_beta, Cl_p, Cl_r, Cl_da, Cl_dr</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>metrics/bw-ft</property>
          <sum>
            <product> <value> -0.12 </value> <property>aero/beta-rad</property> </product>
            <product> <value> -0.26 </value> <property>aero/bi2vel</property> <property>velocities/p-aero-rad_sec</property> </product>
            <product> <value> 0.14 </value> <property>aero/bi2vel</property> <property>velocities/r-aero-rad_sec</property> </product>
            <product> <value> 0.08 </value> <property>fcs/left-aileron-pos-rad</property> </product>
            <product> <value> 0.105 </value> <property>fcs/rudder-pos-rad</property> </product>
          </sum>
        </product>
      </function>
    </axis>
    <axis name="PITCH">
      <function name="aero/moment/pitch">
        <description>Pitch: Cm_0, Cm_alpha, Cm_q, Cm_de</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>metrics/cbarw-ft</property>
          <sum>
            <value> -0.02338 </value>
            <product> <value> -0.38 </value> <property>aero/alpha-rad</property> </product>
            <product> <value> -3.6 </value> <property>aero/ci2vel</property> <property>velocities/q-aero-rad_sec</property> </product>
            <product> <value> -0.5 </value> <property>fcs/elevator-pos-rad</property> </product>
          </sum>
        </product>
      </function>
    </axis>
    <axis name="YAW">
      <function name="aero/moment/yaw">
        <description>Yaw: Cn_beta, Cn_p, Cn_r, Cn_da, Cn_dr</description>
        <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>metrics/bw-ft</property>
          <sum>
            <product> <value> 0.25 </value> <property>aero/beta-rad</property> </product>
            <product> <value> 0.022 </value> <property>aero/bi2vel</property> <property>velocities/p-aero-rad_sec</property> </product>
            <product> <value> -0.35 </value> <property>aero/bi2vel</property> <property>velocities/r-aero-rad_sec</property> </product>
            <product> <value> 0.06 </value> <property>fcs/left-aileron-pos-rad</property> </product>
            <product> <value> -0.032 </value> <property>fcs/rudder-pos-rad</property> </product>
          </sum>
        </product>
      </function>
    </axis>
  </aerodynamics>
</fdm_config>
