<?xml version="1.0" ?>
<!-- Crazyflie 2.x-class quadrotor in X configuration (public Bitcraze / gym-pybullet-drones
     figures): mass 0.027 kg, arm 0.0397 m, kf 3.16e-10 N/rpm^2, km 7.94e-12 N m/rpm^2,
     thrust-to-weight 2.25, max 21703 rpm. One rigid link; envs/quadrotor.py applies the four
     rotor forces at the rotor positions (x, y) = (+-0.0397/sqrt 2, +-0.0397/sqrt 2) in the
     link frame, rotor 0 front-right (+x, -y), then 1 rear-right, 2 rear-left, 3 front-left. -->
<robot name="crazyflie">
  <properties arm="0.0397" kf="3.16e-10" km="7.94e-12" thrust2weight="2.25"
              max_speed_kmh="30" gnd_eff_coeff="11.36859" prop_radius="0.0231348"
              drag_coeff_xy="9.1785e-7" drag_coeff_z="10.311e-7"/>
  <link name="base_link">
    <inertial>
      <origin rpy="0 0 0" xyz="0 0 0"/>
      <mass value="0.027"/>
      <inertia ixx="1.4e-5" ixy="0.0" ixz="0.0" iyy="1.4e-5" iyz="0.0" izz="2.17e-5"/>
    </inertial>
    <visual>
      <origin rpy="0 0 0" xyz="0 0 0"/>
      <geometry>
        <box size="0.03 0.03 0.012"/>
      </geometry>
      <material name="body">
        <color rgba="0.15 0.15 0.15 1"/>
      </material>
    </visual>
    <visual>
      <origin rpy="0 0 0.7853981634" xyz="0 0 0"/>
      <geometry>
        <box size="0.0794 0.006 0.004"/>
      </geometry>
      <material name="arm">
        <color rgba="0.9 0.3 0.1 1"/>
      </material>
    </visual>
    <visual>
      <origin rpy="0 0 -0.7853981634" xyz="0 0 0"/>
      <geometry>
        <box size="0.0794 0.006 0.004"/>
      </geometry>
      <material name="arm"/>
    </visual>
    <collision>
      <origin rpy="0 0 0" xyz="0 0 0"/>
      <geometry>
        <cylinder length="0.025" radius="0.06"/>
      </geometry>
    </collision>
  </link>
</robot>
