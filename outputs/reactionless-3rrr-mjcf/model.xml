<mujoco model="reactionless-3rrr (counterrotation)">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true" />
  <option timestep="0.0001" gravity="0 0 0" integrator="implicitfast" />
  <default>
    <geom contype="0" conaffinity="0" rgba="0.45 0.6 0.8 1" />
    <equality solref="0.0002 1.0" solimp="0.9999 0.9999 0.001 0.5 2" />
  </default>
  <worldbody>
    <body name="base" pos="0 0 0">
      <geom type="cylinder" pos="-0.5196152422706632 -0.3 -0.01" size="0.027999999999999997 0.005" rgba="0.3 0.3 0.3 1" />
      <geom type="cylinder" pos="0.5196152422706632 -0.3 -0.01" size="0.027999999999999997 0.005" rgba="0.3 0.3 0.3 1" />
      <geom type="cylinder" pos="0.0 0.6 -0.01" size="0.027999999999999997 0.005" rgba="0.3 0.3 0.3 1" />
      <body name="leg1_proximal" pos="-0.5196152422706632 -0.3 0.0" euler="0.0 0.0 1.496988685747845">
        <joint name="theta1" type="hinge" axis="0 0 1" ref="1.496988685747845" />
        <inertial pos="0.2 0.0 0.0" mass="0.5" diaginertia="0.006666666666666668 0.006666666666666668 0.006666666666666668" />
        <geom type="capsule" fromto="0.0 0.0 0.0 0.4 0.0 0.0" size="0.013999999999999999" />
        <body name="leg1_distal" pos="0.4 0.0 0.0" euler="0.0 0.0 -1.9467798202990927">
          <joint name="theta4" type="hinge" axis="0 0 1" ref="-1.9467798202990927" />
          <inertial pos="0.2 0.0 0.0" mass="0.5" diaginertia="0.006666666666666668 0.006666666666666668 0.006666666666666668" />
          <geom type="capsule" fromto="0.0 0.0 0.0 0.4 0.0 0.0" size="0.013999999999999999" />
          <body name="platform" pos="0.4 0.0 0.0" euler="0.0 0.0 0.44979113455124775">
            <joint name="platform_hinge" type="hinge" axis="0 0 1" ref="0.44979113455124775" />
            <inertial pos="0.1299038105676658 0.075 0.0" mass="0.6" diaginertia="0.0135 0.0135 0.0135" />
            <site name="platform_joint1" pos="0.0 0.0 0.0" size="0.020999999999999998" />
            <geom type="capsule" fromto="0.0 0.0 0.0 0.2598076211353316 0.0 0.0" size="0.0112" rgba="0.85 0.5 0.2 1" />
            <site name="platform_joint2" pos="0.2598076211353316 0.0 0.0" size="0.020999999999999998" />
            <geom type="capsule" fromto="0.2598076211353316 0.0 0.0 0.1299038105676658 0.22499999999999998 0.0" size="0.0112" rgba="0.85 0.5 0.2 1" />
            <site name="platform_joint3" pos="0.1299038105676658 0.22499999999999998 0.0" size="0.020999999999999998" />
            <geom type="capsule" fromto="0.1299038105676658 0.22499999999999998 0.0 0.0 0.0 0.0" size="0.0112" rgba="0.85 0.5 0.2 1" />
          </body>
        </body>
      </body>
      <body name="leg2_proximal" pos="0.5196152422706632 -0.3 0.0" euler="0.0 0.0 -2.6918015190385454">
        <joint name="theta2" type="hinge" axis="0 0 1" ref="-2.6918015190385454" />
        <inertial pos="0.2 0.0 0.0" mass="0.5" diaginertia="0.006666666666666668 0.006666666666666668 0.006666666666666668" />
        <geom type="capsule" fromto="0.0 0.0 0.0 0.4 0.0 0.0" size="0.013999999999999999" />
        <body name="leg2_distal" pos="0.4 0.0 0.0" euler="0.0 0.0 -1.9467798202990931">
          <joint name="theta5" type="hinge" axis="0 0 1" ref="-1.9467798202990931" />
          <inertial pos="0.2 0.0 0.0" mass="0.5" diaginertia="0.006666666666666668 0.006666666666666668 0.006666666666666668" />
          <geom type="capsule" fromto="0.0 0.0 0.0 0.4 0.0 0.0" size="0.013999999999999999" />
        </body>
      </body>
      <body name="leg3_proximal" pos="0.0 0.6 0.0" euler="0.0 0.0 -0.5974064166453501">
        <joint name="theta3" type="hinge" axis="0 0 1" ref="-0.5974064166453501" />
        <inertial pos="0.2 0.0 0.0" mass="0.5" diaginertia="0.006666666666666668 0.006666666666666668 0.006666666666666668" />
        <geom type="capsule" fromto="0.0 0.0 0.0 0.4 0.0 0.0" size="0.013999999999999999" />
        <body name="leg3_distal" pos="0.4 0.0 0.0" euler="0.0 0.0 -1.946779820299093">
          <joint name="theta6" type="hinge" axis="0 0 1" ref="-1.946779820299093" />
          <inertial pos="0.2 0.0 0.0" mass="0.5" diaginertia="0.006666666666666668 0.006666666666666668 0.006666666666666668" />
          <geom type="capsule" fromto="0.0 0.0 0.0 0.4 0.0 0.0" size="0.013999999999999999" />
        </body>
      </body>
      <body name="leg1_link4" pos="-0.5196152422706632 -0.3 0.0" euler="0.0 0.0 -0.44979113455124775">
        <joint name="leg1_link4_hinge" type="hinge" axis="0 0 1" ref="-0.44979113455124775" />
        <inertial pos="-0.43211111213158404 0.0 0.0" mass="0.6" diaginertia="0.07727353180873255 0.07727353180873255 0.07727353180873255" />
        <geom type="capsule" fromto="-1.0536959084736943 0.0 0.0 0.1894736842105263 0.0 0.0" size="0.0098" rgba="0.4 0.7 0.4 1" />
        <body name="leg1_link1" pos="0.1894736842105263 0.0 0.0" euler="0.0 0.0 1.9467798202990927">
          <joint name="leg1_link1_hinge" type="hinge" axis="0 0 1" ref="1.9467798202990927" />
          <inertial pos="-0.9083263176263249 0.0 0.0" mass="0.41835185508334866" diaginertia="0.050097551677748 0.050097551677748 0.050097551677748" />
          <geom type="capsule" fromto="-1.0536959084736943 0.0 0.0 0.4 0.0 0.0" size="0.0098" rgba="0.4 0.7 0.4 1" />
        </body>
      </body>
      <body name="leg1_rotor_a" pos="-0.5196152422706632 -0.3 0.027999999999999997">
        <joint name="leg1_rotor_a_hinge" type="hinge" axis="0 0 1" ref="0.0" />
        <inertial pos="0.0 0.0 0.0" mass="3.6e-06" diaginertia="0.5339282190424182 0.5339282190424182 0.5339282190424182" />
        <geom type="cylinder" size="0.06999999999999999 0.004" rgba="0.7 0.3 0.3 0.6" />
      </body>
      <body name="leg1_rotor_b" pos="-0.5196152422706632 -0.3 0.027999999999999997">
        <joint name="leg1_rotor_b_hinge" type="hinge" axis="0 0 1" ref="0.0" />
        <inertial pos="0.0 0.0 0.0" mass="3.6e-06" diaginertia="0.2629911538963885 0.2629911538963885 0.2629911538963885" />
        <geom type="cylinder" size="0.06999999999999999 0.004" rgba="0.7 0.3 0.3 0.6" />
      </body>
      <body name="leg2_link4" pos="0.5196152422706632 -0.3 0.0" euler="0.0 0.0 -4.638581339337638">
        <joint name="leg2_link4_hinge" type="hinge" axis="0 0 1" ref="-4.638581339337638" />
        <inertial pos="-0.43211111213158404 0.0 0.0" mass="0.6" diaginertia="0.07727353180873255 0.07727353180873255 0.07727353180873255" />
        <geom type="capsule" fromto="-1.0536959084736943 0.0 0.0 0.1894736842105263 0.0 0.0" size="0.0098" rgba="0.4 0.7 0.4 1" />
        <body name="leg2_link1" pos="0.1894736842105263 0.0 0.0" euler="0.0 0.0 1.9467798202990931">
          <joint name="leg2_link1_hinge" type="hinge" axis="0 0 1" ref="1.9467798202990931" />
          <inertial pos="-0.9083263176263249 0.0 0.0" mass="0.41835185508334866" diaginertia="0.050097551677748 0.050097551677748 0.050097551677748" />
          <geom type="capsule" fromto="-1.0536959084736943 0.0 0.0 0.4 0.0 0.0" size="0.0098" rgba="0.4 0.7 0.4 1" />
        </body>
      </body>
      <body name="leg2_rotor_a" pos="0.5196152422706632 -0.3 0.027999999999999997">
        <joint name="leg2_rotor_a_hinge" type="hinge" axis="0 0 1" ref="0.0" />
        <inertial pos="0.0 0.0 0.0" mass="3.6e-06" diaginertia="0.5339282190424182 0.5339282190424182 0.5339282190424182" />
        <geom type="cylinder" size="0.06999999999999999 0.004" rgba="0.7 0.3 0.3 0.6" />
      </body>
      <body name="leg2_rotor_b" pos="0.5196152422706632 -0.3 0.027999999999999997">
        <joint name="leg2_rotor_b_hinge" type="hinge" axis="0 0 1" ref="0.0" />
        <inertial pos="0.0 0.0 0.0" mass="3.6e-06" diaginertia="0.2629911538963885 0.2629911538963885 0.2629911538963885" />
        <geom type="cylinder" size="0.06999999999999999 0.004" rgba="0.7 0.3 0.3 0.6" />
      </body>
      <body name="leg3_link4" pos="0.0 0.6 0.0" euler="0.0 0.0 -2.544186236944443">
        <joint name="leg3_link4_hinge" type="hinge" axis="0 0 1" ref="-2.544186236944443" />
        <inertial pos="-0.43211111213158404 0.0 0.0" mass="0.6" diaginertia="0.07727353180873255 0.07727353180873255 0.07727353180873255" />
        <geom type="capsule" fromto="-1.0536959084736943 0.0 0.0 0.1894736842105263 0.0 0.0" size="0.0098" rgba="0.4 0.7 0.4 1" />
        <body name="leg3_link1" pos="0.1894736842105263 0.0 0.0" euler="0.0 0.0 1.946779820299093">
          <joint name="leg3_link1_hinge" type="hinge" axis="0 0 1" ref="1.946779820299093" />
          <inertial pos="-0.9083263176263249 0.0 0.0" mass="0.41835185508334866" diaginertia="0.050097551677748 0.050097551677748 0.050097551677748" />
          <geom type="capsule" fromto="-1.0536959084736943 0.0 0.0 0.4 0.0 0.0" size="0.0098" rgba="0.4 0.7 0.4 1" />
        </body>
      </body>
      <body name="leg3_rotor_a" pos="0.0 0.6 0.027999999999999997">
        <joint name="leg3_rotor_a_hinge" type="hinge" axis="0 0 1" ref="0.0" />
        <inertial pos="0.0 0.0 0.0" mass="3.6e-06" diaginertia="0.5339282190424182 0.5339282190424182 0.5339282190424182" />
        <geom type="cylinder" size="0.06999999999999999 0.004" rgba="0.7 0.3 0.3 0.6" />
      </body>
      <body name="leg3_rotor_b" pos="0.0 0.6 0.027999999999999997">
        <joint name="leg3_rotor_b_hinge" type="hinge" axis="0 0 1" ref="0.0" />
        <inertial pos="0.0 0.0 0.0" mass="3.6e-06" diaginertia="0.2629911538963885 0.2629911538963885 0.2629911538963885" />
        <geom type="cylinder" size="0.06999999999999999 0.004" rgba="0.7 0.3 0.3 0.6" />
      </body>
    </body>
  </worldbody>
  <equality>
    <connect name="close_leg2" body1="leg2_distal" body2="platform" anchor="0.4 0.0 0.0" />
    <connect name="close_leg3" body1="leg3_distal" body2="platform" anchor="0.4 0.0 0.0" />
    <connect name="parallelogram1" body1="leg1_link1" body2="leg1_distal" anchor="0.4 0.0 0.0" />
    <joint name="gear_leg1_a" joint1="leg1_rotor_a_hinge" joint2="theta1" polycoef="0.0 -1.0 0.0 0.0 0.0" />
    <joint name="gear_leg1_b" joint1="leg1_rotor_b_hinge" joint2="leg1_link4_hinge" polycoef="0.0 -1.0 0.0 0.0 0.0" />
    <connect name="parallelogram2" body1="leg2_link1" body2="leg2_distal" anchor="0.4 0.0 0.0" />
    <joint name="gear_leg2_a" joint1="leg2_rotor_a_hinge" joint2="theta2" polycoef="0.0 -1.0 0.0 0.0 0.0" />
    <joint name="gear_leg2_b" joint1="leg2_rotor_b_hinge" joint2="leg2_link4_hinge" polycoef="0.0 -1.0 0.0 0.0 0.0" />
    <connect name="parallelogram3" body1="leg3_link1" body2="leg3_distal" anchor="0.4 0.0 0.0" />
    <joint name="gear_leg3_a" joint1="leg3_rotor_a_hinge" joint2="theta3" polycoef="0.0 -1.0 0.0 0.0 0.0" />
    <joint name="gear_leg3_b" joint1="leg3_rotor_b_hinge" joint2="leg3_link4_hinge" polycoef="0.0 -1.0 0.0 0.0 0.0" />
  </equality>
  <actuator>
    <position name="servo1" joint="theta1" kp="27261.24877453564" />
    <position name="servo2" joint="theta2" kp="27261.24877453564" />
    <position name="servo3" joint="theta3" kp="27261.24877453564" />
    <velocity name="servo1_rate" joint="theta1" kv="433.8762497325222" />
    <velocity name="servo2_rate" joint="theta2" kv="433.8762497325222" />
    <velocity name="servo3_rate" joint="theta3" kv="433.8762497325222" />
    <motor name="servo1_torque" joint="theta1" gear="1" />
    <motor name="servo2_torque" joint="theta2" gear="1" />
    <motor name="servo3_torque" joint="theta3" gear="1" />
  </actuator>
</mujoco>
