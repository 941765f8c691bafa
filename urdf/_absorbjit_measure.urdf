<?xml version="1.0"?>
<!-- The open reference engine's timing gear train: a 12.7 l inline-six, firing order 1-5-3-6-2-4,
     ten spur gears in two planes, camshaft with 12 valve groups, FIP, air compressor, coolant and
     power-steering pumps. Written by tools/make_timing_train.py; every number: docs/timing-train.md. -->
<robot name="timing_train_i6" xmlns:em="urn:engine-model:gear-train:1">
  <link name="world"/>
  <!-- crank: z = 45, d = 157.5 mm, b = 30 mm, bore 110 mm: blank 2.35 kg, 0.01084 kg m^2; crankshaft (prescribed speed) 0 kg m^2 -->
  <link name="crank_cx"/><link name="crank_cy"/>
  <link name="crank_gear"><inertial><origin xyz="0 0 0"/><mass value="2.35016"/><inertia ixx="0.00542098" iyy="0.00542098" izz="0.010842" ixy="0" ixz="0" iyz="0"/></inertial>
    <em:gear teeth="45" module="0.0035" pressure_angle="20" face_width="0.03"/></link>
  <joint name="crank_x" type="prismatic"><parent link="world"/><child link="crank_cx"/><origin xyz="0 0 0"/><axis xyz="1 0 0"/><limit lower="-0.01" upper="0.01" effort="1e9" velocity="1e3"/>
    <em:bearing stiffness="1e+09" damping="19391.4"/></joint>
  <joint name="crank_y" type="prismatic"><parent link="crank_cx"/><child link="crank_cy"/><axis xyz="0 1 0"/><limit lower="-0.01" upper="0.01" effort="1e9" velocity="1e3"/>
    <em:bearing stiffness="1e+09" damping="19391.4"/></joint>
  <joint name="crank_rot" type="continuous"><parent link="crank_cy"/><child link="crank_gear"/><axis xyz="0 0 1"/></joint>
  <!-- idler1a: z = 60, d = 210.0 mm, b = 30 mm, bore 50 mm: blank 7.694 kg, 0.04482 kg m^2; compound idler 1, plane 1 0 kg m^2 -->
  <link name="idler1_cx"/><link name="idler1_cy"/>
  <link name="idler1a_gear"><inertial><origin xyz="0 0 0"/><mass value="7.69439"/><inertia ixx="0.0224099" iyy="0.0224099" izz="0.0448198" ixy="0" ixz="0" iyz="0"/></inertial>
    <em:gear teeth="60" module="0.0035" pressure_angle="20" face_width="0.03"/></link>
  <joint name="idler1_x" type="prismatic"><parent link="world"/><child link="idler1_cx"/><origin xyz="-0.091875 0.159132168 0"/><axis xyz="1 0 0"/><limit lower="-0.01" upper="0.01" effort="1e9" velocity="1e3"/>
    <em:bearing stiffness="3e+08" damping="22267.6"/></joint>
  <joint name="idler1_y" type="prismatic"><parent link="idler1_cx"/><child link="idler1_cy"/><axis xyz="0 1 0"/><limit lower="-0.01" upper="0.01" effort="1e9" velocity="1e3"/>
    <em:bearing stiffness="3e+08" damping="22267.6"/></joint>
  <joint name="idler1_rot" type="continuous"><parent link="idler1_cy"/><child link="idler1a_gear"/><axis xyz="0 0 1"/></joint>
  <!-- idler1b: z = 40, d = 140.0 mm, b = 25 mm, bore 50 mm: blank 2.636 kg, 0.007281 kg m^2; compound idler 1, plane 2 0 kg m^2 -->
  <link name="idler1b_gear"><inertial><origin xyz="0 0 0"/><mass value="2.6357"/><inertia ixx="0.00364056" iyy="0.00364056" izz="0.00728112" ixy="0" ixz="0" iyz="0"/></inertial>
    <em:gear teeth="40" module="0.0035" pressure_angle="20" face_width="0.025"/></link>
  <joint name="idler1_hub" type="revolute"><parent link="idler1a_gear"/><child link="idler1b_gear"/><origin xyz="0 0 0.04"/><axis xyz="0 0 1"/><limit lower="-3.2" upper="3.2" effort="1e9" velocity="1e4"/></joint>
  <!-- fip: z = 30, d = 105.0 mm, b = 30 mm, bore 25 mm: blank 1.924 kg, 0.002801 kg m^2; FIP shaft, two-lobe cam, coupling 0.0016 kg m^2 -->
  <link name="fip_cx"/><link name="fip_cy"/>
  <link name="fip_gear"><inertial><origin xyz="0 0 0"/><mass value="1.9236"/><inertia ixx="0.00220062" iyy="0.00220062" izz="0.00440124" ixy="0" ixz="0" iyz="0"/></inertial>
    <em:gear teeth="30" module="0.0035" pressure_angle="20" face_width="0.03"/></link>
  <joint name="fip_x" type="prismatic"><parent link="world"/><child link="fip_cx"/><origin xyz="-0.239876588 0.105263995 0"/><axis xyz="1 0 0"/><limit lower="-0.01" upper="0.01" effort="1e9" velocity="1e3"/>
    <em:bearing stiffness="1.5e+08" damping="1698.65"/></joint>
  <joint name="fip_y" type="prismatic"><parent link="fip_cx"/><child link="fip_cy"/><axis xyz="0 1 0"/><limit lower="-0.01" upper="0.01" effort="1e9" velocity="1e3"/>
    <em:bearing stiffness="1.5e+08" damping="1698.65"/></joint>
  <joint name="fip_rot" type="continuous"><parent link="fip_cy"/><child link="fip_gear"/><axis xyz="0 0 1"/></joint>
  <!-- compressor: z = 36, d = 126.0 mm, b = 25 mm, bore 30 mm: blank 2.308 kg, 0.004841 kg m^2; air compressor crankshaft + rods 0.006 kg m^2 -->
  <link name="compressor_cx"/><link name="compressor_cy"/>
  <link name="compressor_gear"><inertial><origin xyz="0 0 0"/><mass value="2.30832"/><inertia ixx="0.00542027" iyy="0.00542027" izz="0.0108405" ixy="0" ixz="0" iyz="0"/></inertial>
    <em:gear teeth="36" module="0.0035" pressure_angle="20" face_width="0.025"/></link>
  <joint name="compressor_x" type="prismatic"><parent link="world"/><child link="compressor_cx"/><origin xyz="0.139596499 0.0246146292 0"/><axis xyz="1 0 0"/><limit lower="-0.01" upper="0.01" effort="1e9" velocity="1e3"/>
    <em:bearing stiffness="1.5e+08" damping="3721.55"/></joint>
  <joint name="compressor_y" type="prismatic"><parent link="compressor_cx"/><child link="compressor_cy"/><axis xyz="0 1 0"/><limit lower="-0.01" upper="0.01" effort="1e9" velocity="1e3"/>
    <em:bearing stiffness="1.5e+08" damping="3721.55"/></joint>
  <joint name="compressor_rot" type="continuous"><parent link="compressor_cy"/><child link="compressor_gear"/><axis xyz="0 0 1"/></joint>
  <!-- coolant: z = 32, d = 112.0 mm, b = 25 mm, bore 25 mm: blank 1.837 kg, 0.003024 kg m^2; coolant pump shaft + impeller 0.0012 kg m^2 -->
  <link name="coolant_cx"/><link name="coolant_cy"/>
  <link name="coolant_gear"><inertial><origin xyz="0 0 0"/><mass value="1.83713"/><inertia ixx="0.00211207" iyy="0.00211207" izz="0.00422414" ixy="0" ixz="0" iyz="0"/></inertial>
    <em:gear teeth="32" module="0.0035" pressure_angle="20" face_width="0.025"/></link>
  <joint name="coolant_x" type="prismatic"><parent link="world"/><child link="coolant_cx"/><origin xyz="-0.011375 0.298562258 0"/><axis xyz="1 0 0"/><limit lower="-0.01" upper="0.01" effort="1e9" velocity="1e3"/>
    <em:bearing stiffness="1e+08" damping="1355.41"/></joint>
  <joint name="coolant_y" type="prismatic"><parent link="coolant_cx"/><child link="coolant_cy"/><axis xyz="0 1 0"/><limit lower="-0.01" upper="0.01" effort="1e9" velocity="1e3"/>
    <em:bearing stiffness="1e+08" damping="1355.41"/></joint>
  <joint name="coolant_rot" type="continuous"><parent link="coolant_cy"/><child link="coolant_gear"/><axis xyz="0 0 1"/></joint>
  <!-- idler2: z = 50, d = 175.0 mm, b = 25 mm, bore 50 mm: blank 4.335 kg, 0.01795 kg m^2; idler 2 0 kg m^2 -->
  <link name="idler2_cx"/><link name="idler2_cy"/>
  <link name="idler2_gear"><inertial><origin xyz="0 0 0"/><mass value="4.33503"/><inertia ixx="0.00897487" iyy="0.00897487" izz="0.0179497" ixy="0" ixz="0" iyz="0"/></inertial>
    <em:gear teeth="50" module="0.0035" pressure_angle="20" face_width="0.025"/></link>
  <joint name="idler2_x" type="prismatic"><parent link="world"/><child link="idler2_cx"/><origin xyz="-0.0380068274 0.307133756 0.04"/><axis xyz="1 0 0"/><limit lower="-0.01" upper="0.01" effort="1e9" velocity="1e3"/>
    <em:bearing stiffness="2.5e+08" damping="13168.2"/></joint>
  <joint name="idler2_y" type="prismatic"><parent link="idler2_cx"/><child link="idler2_cy"/><axis xyz="0 1 0"/><limit lower="-0.01" upper="0.01" effort="1e9" velocity="1e3"/>
    <em:bearing stiffness="2.5e+08" damping="13168.2"/></joint>
  <joint name="idler2_rot" type="continuous"><parent link="idler2_cy"/><child link="idler2_gear"/><axis xyz="0 0 1"/></joint>
  <!-- idler3: z = 48, d = 168.0 mm, b = 25 mm, bore 50 mm: blank 3.965 kg, 0.01523 kg m^2; idler 3 0 kg m^2 -->
  <link name="idler3_cx"/><link name="idler3_cy"/>
  <link name="idler3_gear"><inertial><origin xyz="0 0 0"/><mass value="3.96495"/><inertia ixx="0.0076137" iyy="0.0076137" izz="0.0152274" ixy="0" ixz="0" iyz="0"/></inertial>
    <em:gear teeth="48" module="0.0035" pressure_angle="20" face_width="0.025"/></link>
  <joint name="idler3_x" type="prismatic"><parent link="world"/><child link="idler3_cx"/><origin xyz="-0.096663282 0.46829104 0.04"/><axis xyz="1 0 0"/><limit lower="-0.01" upper="0.01" effort="1e9" velocity="1e3"/>
    <em:bearing stiffness="2.5e+08" damping="12593.6"/></joint>
  <joint name="idler3_y" type="prismatic"><parent link="idler3_cx"/><child link="idler3_cy"/><axis xyz="0 1 0"/><limit lower="-0.01" upper="0.01" effort="1e9" velocity="1e3"/>
    <em:bearing stiffness="2.5e+08" damping="12593.6"/></joint>
  <joint name="idler3_rot" type="continuous"><parent link="idler3_cy"/><child link="idler3_gear"/><axis xyz="0 0 1"/></joint>
  <!-- cam: z = 60, d = 210.0 mm, b = 25 mm, bore 60 mm: blank 6.242 kg, 0.03722 kg m^2; camshaft gear (camshaft: own bodies) 0 kg m^2 -->
  <link name="cam_cx"/><link name="cam_cy"/>
  <link name="cam_gear"><inertial><origin xyz="0 0 0"/><mass value="6.24244"/><inertia ixx="0.0186103" iyy="0.0186103" izz="0.0372206" ixy="0" ixz="0" iyz="0"/></inertial>
    <em:gear teeth="60" module="0.0035" pressure_angle="20" face_width="0.025"/></link>
  <link name="cam_gear_pendulum1"><inertial><origin xyz="0.000532 0 0"/><mass value="0.1874"/><inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="cam_gear_pendulum1_pivot" type="revolute"><parent link="cam_gear"/><child link="cam_gear_pendulum1"/><origin xyz="0.0805 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-1.5" upper="1.5" effort="1e9" velocity="1e4"/></joint>
  <link name="cam_gear_pendulum2"><inertial><origin xyz="0.000532 0 0"/><mass value="0.1874"/><inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="cam_gear_pendulum2_pivot" type="revolute"><parent link="cam_gear"/><child link="cam_gear_pendulum2"/><origin xyz="0 0.0805 0" rpy="0 0 1.5707963267948966"/><axis xyz="0 0 1"/><limit lower="-1.5" upper="1.5" effort="1e9" velocity="1e4"/></joint>
  <link name="cam_gear_pendulum3"><inertial><origin xyz="0.000532 0 0"/><mass value="0.1874"/><inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="cam_gear_pendulum3_pivot" type="revolute"><parent link="cam_gear"/><child link="cam_gear_pendulum3"/><origin xyz="-0.0805 0 0" rpy="0 0 3.141592653589793"/><axis xyz="0 0 1"/><limit lower="-1.5" upper="1.5" effort="1e9" velocity="1e4"/></joint>
  <link name="cam_gear_pendulum4"><inertial><origin xyz="0.000532 0 0"/><mass value="0.1874"/><inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="cam_gear_pendulum4_pivot" type="revolute"><parent link="cam_gear"/><child link="cam_gear_pendulum4"/><origin xyz="0 -0.0805 0" rpy="0 0 4.71238898038469"/><axis xyz="0 0 1"/><limit lower="-1.5" upper="1.5" effort="1e9" velocity="1e4"/></joint>
  <em:absorber gear="cam_gear" count="4" mass="0.1874" pivot_radius="0.0805" length="0.000532"/>
  <joint name="cam_x" type="prismatic"><parent link="world"/><child link="cam_cx"/><origin xyz="-0.00216328201 0.631969841 0.04"/><axis xyz="1 0 0"/><limit lower="-0.01" upper="0.01" effort="1e9" velocity="1e3"/>
    <em:bearing stiffness="3e+08" damping="17310"/></joint>
  <joint name="cam_y" type="prismatic"><parent link="cam_cx"/><child link="cam_cy"/><axis xyz="0 1 0"/><limit lower="-0.01" upper="0.01" effort="1e9" velocity="1e3"/>
    <em:bearing stiffness="3e+08" damping="17310"/></joint>
  <joint name="cam_rot" type="continuous"><parent link="cam_cy"/><child link="cam_gear"/><axis xyz="0 0 1"/></joint>
  <!-- steering: z = 24, d = 84.0 mm, b = 20 mm, bore 20 mm: blank 0.8207 kg, 0.0007649 kg m^2; power-steering pump rotor + shaft 0.0003 kg m^2 -->
  <link name="steering_cx"/><link name="steering_cy"/>
  <link name="steering_gear"><inertial><origin xyz="0 0 0"/><mass value="0.820735"/><inertia ixx="0.000532462" iyy="0.000532462" izz="0.00106492" ixy="0" ixz="0" iyz="0"/></inertial>
    <em:gear teeth="24" module="0.0035" pressure_angle="20" face_width="0.02"/></link>
  <joint name="steering_x" type="prismatic"><parent link="world"/><child link="steering_cx"/><origin xyz="0.083683367 0.262842147 0.04"/><axis xyz="1 0 0"/><limit lower="-0.01" upper="0.01" effort="1e9" velocity="1e3"/>
    <em:bearing stiffness="8e+07" damping="810.301"/></joint>
  <joint name="steering_y" type="prismatic"><parent link="steering_cx"/><child link="steering_cy"/><axis xyz="0 1 0"/><limit lower="-0.01" upper="0.01" effort="1e9" velocity="1e3"/>
    <em:bearing stiffness="8e+07" damping="810.301"/></joint>
  <joint name="steering_rot" type="continuous"><parent link="steering_cy"/><child link="steering_gear"/><axis xyz="0 0 1"/></joint>
  <!-- camshaft: three segments on absolute rotations, coupled in torsion -->
  <link name="camshaft_56"><inertial><origin xyz="0 0 0"/><mass value="5.13333"/><inertia ixx="0.05" iyy="0.05" izz="0.004" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="camshaft_56_rot" type="continuous"><parent link="world"/><child link="camshaft_56"/><origin xyz="-0.00216328201 0.631969841 -0.22"/><axis xyz="0 0 1"/></joint>
  <link name="camshaft_34"><inertial><origin xyz="0 0 0"/><mass value="5.13333"/><inertia ixx="0.05" iyy="0.05" izz="0.004" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="camshaft_34_rot" type="continuous"><parent link="world"/><child link="camshaft_34"/><origin xyz="-0.00216328201 0.631969841 -0.54"/><axis xyz="0 0 1"/></joint>
  <link name="camshaft_12"><inertial><origin xyz="0 0 0"/><mass value="5.13333"/><inertia ixx="0.05" iyy="0.05" izz="0.004" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="camshaft_12_rot" type="continuous"><parent link="world"/><child link="camshaft_12"/><origin xyz="-0.00216328201 0.631969841 -0.86"/><axis xyz="0 0 1"/></joint>
  <!-- valvetrain: per group a valve (bridge, 2 valves, 1/3 springs) on the world and a rocker
       (reduced to the valve side) on the valve; coordinates are valve lift -->
  <link name="cyl1_in_valve"><inertial><origin xyz="0 0 0"/><mass value="0.526667"/><inertia ixx="0.0001" iyy="0.0001" izz="0.0001" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="cyl1_in_rocker"><inertial><origin xyz="0 0 0"/><mass value="0.260417"/><inertia ixx="0.0001" iyy="0.0001" izz="0.0001" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="cyl1_in_valve" type="prismatic"><parent link="world"/><child link="cyl1_in_valve"/><origin xyz="-0.0371633 0.53197 -0.92"/><axis xyz="0 -1 0"/><limit lower="-0.01" upper="0.01" effort="1e9" velocity="1e3"/></joint>
  <joint name="cyl1_in_rocker" type="prismatic"><parent link="cyl1_in_valve"/><child link="cyl1_in_rocker"/><origin xyz="0 0.05 0"/><axis xyz="0 -1 0"/><limit lower="-0.01" upper="0.01" effort="1e9" velocity="1e3"/></joint>
  <link name="cyl1_ex_valve"><inertial><origin xyz="0 0 0"/><mass value="0.506667"/><inertia ixx="0.0001" iyy="0.0001" izz="0.0001" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="cyl1_ex_rocker"><inertial><origin xyz="0 0 0"/><mass value="0.260417"/><inertia ixx="0.0001" iyy="0.0001" izz="0.0001" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="cyl1_ex_valve" type="prismatic"><parent link="world"/><child link="cyl1_ex_valve"/><origin xyz="0.0328367 0.53197 -0.92"/><axis xyz="0 -1 0"/><limit lower="-0.01" upper="0.01" effort="1e9" velocity="1e3"/></joint>
  <joint name="cyl1_ex_rocker" type="prismatic"><parent link="cyl1_ex_valve"/><child link="cyl1_ex_rocker"/><origin xyz="0 0.05 0"/><axis xyz="0 -1 0"/><limit lower="-0.01" upper="0.01" effort="1e9" velocity="1e3"/></joint>
  <link name="cyl2_in_valve"><inertial><origin xyz="0 0 0"/><mass value="0.526667"/><inertia ixx="0.0001" iyy="0.0001" izz="0.0001" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="cyl2_in_rocker"><inertial><origin xyz="0 0 0"/><mass value="0.260417"/><inertia ixx="0.0001" iyy="0.0001" izz="0.0001" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="cyl2_in_valve" type="prismatic"><parent link="world"/><child link="cyl2_in_valve"/><origin xyz="-0.0371633 0.53197 -0.76"/><axis xyz="0 -1 0"/><limit lower="-0.01" upper="0.01" effort="1e9" velocity="1e3"/></joint>
  <joint name="cyl2_in_rocker" type="prismatic"><parent link="cyl2_in_valve"/><child link="cyl2_in_rocker"/><origin xyz="0 0.05 0"/><axis xyz="0 -1 0"/><limit lower="-0.01" upper="0.01" effort="1e9" velocity="1e3"/></joint>
  <link name="cyl2_ex_valve"><inertial><origin xyz="0 0 0"/><mass value="0.506667"/><inertia ixx="0.0001" iyy="0.0001" izz="0.0001" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="cyl2_ex_rocker"><inertial><origin xyz="0 0 0"/><mass value="0.260417"/><inertia ixx="0.0001" iyy="0.0001" izz="0.0001" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="cyl2_ex_valve" type="prismatic"><parent link="world"/><child link="cyl2_ex_valve"/><origin xyz="0.0328367 0.53197 -0.76"/><axis xyz="0 -1 0"/><limit lower="-0.01" upper="0.01" effort="1e9" velocity="1e3"/></joint>
  <joint name="cyl2_ex_rocker" type="prismatic"><parent link="cyl2_ex_valve"/><child link="cyl2_ex_rocker"/><origin xyz="0 0.05 0"/><axis xyz="0 -1 0"/><limit lower="-0.01" upper="0.01" effort="1e9" velocity="1e3"/></joint>
  <link name="cyl3_in_valve"><inertial><origin xyz="0 0 0"/><mass value="0.526667"/><inertia ixx="0.0001" iyy="0.0001" izz="0.0001" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="cyl3_in_rocker"><inertial><origin xyz="0 0 0"/><mass value="0.260417"/><inertia ixx="0.0001" iyy="0.0001" izz="0.0001" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="cyl3_in_valve" type="prismatic"><parent link="world"/><child link="cyl3_in_valve"/><origin xyz="-0.0371633 0.53197 -0.6"/><axis xyz="0 -1 0"/><limit lower="-0.01" upper="0.01" effort="1e9" velocity="1e3"/></joint>
  <joint name="cyl3_in_rocker" type="prismatic"><parent link="cyl3_in_valve"/><child link="cyl3_in_rocker"/><origin xyz="0 0.05 0"/><axis xyz="0 -1 0"/><limit lower="-0.01" upper="0.01" effort="1e9" velocity="1e3"/></joint>
  <link name="cyl3_ex_valve"><inertial><origin xyz="0 0 0"/><mass value="0.506667"/><inertia ixx="0.0001" iyy="0.0001" izz="0.0001" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="cyl3_ex_rocker"><inertial><origin xyz="0 0 0"/><mass value="0.260417"/><inertia ixx="0.0001" iyy="0.0001" izz="0.0001" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="cyl3_ex_valve" type="prismatic"><parent link="world"/><child link="cyl3_ex_valve"/><origin xyz="0.0328367 0.53197 -0.6"/><axis xyz="0 -1 0"/><limit lower="-0.01" upper="0.01" effort="1e9" velocity="1e3"/></joint>
  <joint name="cyl3_ex_rocker" type="prismatic"><parent link="cyl3_ex_valve"/><child link="cyl3_ex_rocker"/><origin xyz="0 0.05 0"/><axis xyz="0 -1 0"/><limit lower="-0.01" upper="0.01" effort="1e9" velocity="1e3"/></joint>
  <link name="cyl4_in_valve"><inertial><origin xyz="0 0 0"/><mass value="0.526667"/><inertia ixx="0.0001" iyy="0.0001" izz="0.0001" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="cyl4_in_rocker"><inertial><origin xyz="0 0 0"/><mass value="0.260417"/><inertia ixx="0.0001" iyy="0.0001" izz="0.0001" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="cyl4_in_valve" type="prismatic"><parent link="world"/><child link="cyl4_in_valve"/><origin xyz="-0.0371633 0.53197 -0.44"/><axis xyz="0 -1 0"/><limit lower="-0.01" upper="0.01" effort="1e9" velocity="1e3"/></joint>
  <joint name="cyl4_in_rocker" type="prismatic"><parent link="cyl4_in_valve"/><child link="cyl4_in_rocker"/><origin xyz="0 0.05 0"/><axis xyz="0 -1 0"/><limit lower="-0.01" upper="0.01" effort="1e9" velocity="1e3"/></joint>
  <link name="cyl4_ex_valve"><inertial><origin xyz="0 0 0"/><mass value="0.506667"/><inertia ixx="0.0001" iyy="0.0001" izz="0.0001" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="cyl4_ex_rocker"><inertial><origin xyz="0 0 0"/><mass value="0.260417"/><inertia ixx="0.0001" iyy="0.0001" izz="0.0001" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="cyl4_ex_valve" type="prismatic"><parent link="world"/><child link="cyl4_ex_valve"/><origin xyz="0.0328367 0.53197 -0.44"/><axis xyz="0 -1 0"/><limit lower="-0.01" upper="0.01" effort="1e9" velocity="1e3"/></joint>
  <joint name="cyl4_ex_rocker" type="prismatic"><parent link="cyl4_ex_valve"/><child link="cyl4_ex_rocker"/><origin xyz="0 0.05 0"/><axis xyz="0 -1 0"/><limit lower="-0.01" upper="0.01" effort="1e9" velocity="1e3"/></joint>
  <link name="cyl5_in_valve"><inertial><origin xyz="0 0 0"/><mass value="0.526667"/><inertia ixx="0.0001" iyy="0.0001" izz="0.0001" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="cyl5_in_rocker"><inertial><origin xyz="0 0 0"/><mass value="0.260417"/><inertia ixx="0.0001" iyy="0.0001" izz="0.0001" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="cyl5_in_valve" type="prismatic"><parent link="world"/><child link="cyl5_in_valve"/><origin xyz="-0.0371633 0.53197 -0.28"/><axis xyz="0 -1 0"/><limit lower="-0.01" upper="0.01" effort="1e9" velocity="1e3"/></joint>
  <joint name="cyl5_in_rocker" type="prismatic"><parent link="cyl5_in_valve"/><child link="cyl5_in_rocker"/><origin xyz="0 0.05 0"/><axis xyz="0 -1 0"/><limit lower="-0.01" upper="0.01" effort="1e9" velocity="1e3"/></joint>
  <link name="cyl5_ex_valve"><inertial><origin xyz="0 0 0"/><mass value="0.506667"/><inertia ixx="0.0001" iyy="0.0001" izz="0.0001" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="cyl5_ex_rocker"><inertial><origin xyz="0 0 0"/><mass value="0.260417"/><inertia ixx="0.0001" iyy="0.0001" izz="0.0001" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="cyl5_ex_valve" type="prismatic"><parent link="world"/><child link="cyl5_ex_valve"/><origin xyz="0.0328367 0.53197 -0.28"/><axis xyz="0 -1 0"/><limit lower="-0.01" upper="0.01" effort="1e9" velocity="1e3"/></joint>
  <joint name="cyl5_ex_rocker" type="prismatic"><parent link="cyl5_ex_valve"/><child link="cyl5_ex_rocker"/><origin xyz="0 0.05 0"/><axis xyz="0 -1 0"/><limit lower="-0.01" upper="0.01" effort="1e9" velocity="1e3"/></joint>
  <link name="cyl6_in_valve"><inertial><origin xyz="0 0 0"/><mass value="0.526667"/><inertia ixx="0.0001" iyy="0.0001" izz="0.0001" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="cyl6_in_rocker"><inertial><origin xyz="0 0 0"/><mass value="0.260417"/><inertia ixx="0.0001" iyy="0.0001" izz="0.0001" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="cyl6_in_valve" type="prismatic"><parent link="world"/><child link="cyl6_in_valve"/><origin xyz="-0.0371633 0.53197 -0.12"/><axis xyz="0 -1 0"/><limit lower="-0.01" upper="0.01" effort="1e9" velocity="1e3"/></joint>
  <joint name="cyl6_in_rocker" type="prismatic"><parent link="cyl6_in_valve"/><child link="cyl6_in_rocker"/><origin xyz="0 0.05 0"/><axis xyz="0 -1 0"/><limit lower="-0.01" upper="0.01" effort="1e9" velocity="1e3"/></joint>
  <link name="cyl6_ex_valve"><inertial><origin xyz="0 0 0"/><mass value="0.506667"/><inertia ixx="0.0001" iyy="0.0001" izz="0.0001" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="cyl6_ex_rocker"><inertial><origin xyz="0 0 0"/><mass value="0.260417"/><inertia ixx="0.0001" iyy="0.0001" izz="0.0001" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="cyl6_ex_valve" type="prismatic"><parent link="world"/><child link="cyl6_ex_valve"/><origin xyz="0.0328367 0.53197 -0.12"/><axis xyz="0 -1 0"/><limit lower="-0.01" upper="0.01" effort="1e9" velocity="1e3"/></joint>
  <joint name="cyl6_ex_rocker" type="prismatic"><parent link="cyl6_ex_valve"/><child link="cyl6_ex_rocker"/><origin xyz="0 0.05 0"/><axis xyz="0 -1 0"/><limit lower="-0.01" upper="0.01" effort="1e9" velocity="1e3"/></joint>
  <!-- meshes: ISO 6336-1 stiffness, damping ratio, ISO/TR 10064-2 minimum backlash -->
  <em:mesh name="crank_idler1" gear_a="crank_gear" gear_b="idler1a_gear" stiffness="iso6336" damping_ratio="0.1" backlash="0.00017125" line_of_action="auto"/>
  <em:mesh name="crank_compressor" gear_a="crank_gear" gear_b="compressor_gear" stiffness="iso6336" damping_ratio="0.1" backlash="0.00015725" line_of_action="auto"/>
  <em:mesh name="idler1_fip" gear_a="idler1a_gear" gear_b="fip_gear" stiffness="iso6336" damping_ratio="0.1" backlash="0.0001625" line_of_action="auto"/>
  <em:mesh name="idler1_coolant" gear_a="idler1a_gear" gear_b="coolant_gear" stiffness="iso6336" damping_ratio="0.1" backlash="0.000163667" line_of_action="auto"/>
  <em:mesh name="idler1_idler2" gear_a="idler1b_gear" gear_b="idler2_gear" stiffness="iso6336" damping_ratio="0.1" backlash="0.0001625" line_of_action="auto"/>
  <em:mesh name="idler2_idler3" gear_a="idler2_gear" gear_b="idler3_gear" stiffness="iso6336" damping_ratio="0.1" backlash="0.000167167" line_of_action="auto"/>
  <em:mesh name="idler3_cam" gear_a="idler3_gear" gear_b="cam_gear" stiffness="iso6336" damping_ratio="0.1" backlash="0.000173" line_of_action="auto"/>
  <em:mesh name="idler2_steering" gear_a="idler2_gear" gear_b="steering_gear" stiffness="iso6336" damping_ratio="0.1" backlash="0.000153167" line_of_action="auto"/>
  <em:spring joint="idler1_hub" stiffness="6.81529e+06" damping="8.26444"/>
  <em:contact name="torsion_cam_56" joints="cam_rot camshaft_56_rot" coefficients="1 -1" sides="two" backlash="0" stiffness="223124" damping="1.13553"/>
  <em:contact name="torsion_camshaft_56_34" joints="camshaft_56_rot camshaft_34_rot" coefficients="1 -1" sides="two" backlash="0" stiffness="153398" damping="0.700624"/>
  <em:contact name="torsion_camshaft_34_12" joints="camshaft_34_rot camshaft_12_rot" coefficients="1 -1" sides="two" backlash="0" stiffness="153398" damping="0.700624"/>
  <em:spring joint="cyl1_in_valve" stiffness="90000" damping="30" preload="900"/>
  <em:spring joint="cyl1_in_rocker" stiffness="3e+07" damping="228.64" preload="60"/>
  <em:contact name="cyl1_in_cam" joints="cyl1_in_valve cyl1_in_rocker" coefficients="-1 -1" cam_joint="camshaft_12_rot" cam_file="../torques/cam_intake.csv" cam_phase="55" cam_scale="1.5" stiffness="1.77778e+08" damping="680.414"/>
  <em:contact name="cyl1_in_seat" joints="cyl1_in_valve" coefficients="-1" stiffness="3e+08" damping="5027.92"/>
  <em:spring joint="cyl1_ex_valve" stiffness="90000" damping="30" preload="900"/>
  <em:spring joint="cyl1_ex_rocker" stiffness="3e+07" damping="227.162" preload="60"/>
  <em:contact name="cyl1_ex_cam" joints="cyl1_ex_valve cyl1_ex_rocker" coefficients="-1 -1" cam_joint="camshaft_12_rot" cam_file="../torques/cam_exhaust.csv" cam_phase="305" cam_scale="1.5" stiffness="1.77778e+08" damping="680.414"/>
  <em:contact name="cyl1_ex_seat" joints="cyl1_ex_valve" coefficients="-1" stiffness="3e+08" damping="4931.53"/>
  <em:load name="cyl1_ex_gas" joint="cyl1_ex_valve" angle_joint="camshaft_12_rot" file="../torques/gas_exhaust_{rpm}.csv" phase="0"/>
  <em:spring joint="cyl2_in_valve" stiffness="90000" damping="30" preload="900"/>
  <em:spring joint="cyl2_in_rocker" stiffness="3e+07" damping="228.64" preload="60"/>
  <em:contact name="cyl2_in_cam" joints="cyl2_in_valve cyl2_in_rocker" coefficients="-1 -1" cam_joint="camshaft_12_rot" cam_file="../torques/cam_intake.csv" cam_phase="295" cam_scale="1.5" stiffness="1.77778e+08" damping="680.414"/>
  <em:contact name="cyl2_in_seat" joints="cyl2_in_valve" coefficients="-1" stiffness="3e+08" damping="5027.92"/>
  <em:spring joint="cyl2_ex_valve" stiffness="90000" damping="30" preload="900"/>
  <em:spring joint="cyl2_ex_rocker" stiffness="3e+07" damping="227.162" preload="60"/>
  <em:contact name="cyl2_ex_cam" joints="cyl2_ex_valve cyl2_ex_rocker" coefficients="-1 -1" cam_joint="camshaft_12_rot" cam_file="../torques/cam_exhaust.csv" cam_phase="185" cam_scale="1.5" stiffness="1.77778e+08" damping="680.414"/>
  <em:contact name="cyl2_ex_seat" joints="cyl2_ex_valve" coefficients="-1" stiffness="3e+08" damping="4931.53"/>
  <em:load name="cyl2_ex_gas" joint="cyl2_ex_valve" angle_joint="camshaft_12_rot" file="../torques/gas_exhaust_{rpm}.csv" phase="240"/>
  <em:spring joint="cyl3_in_valve" stiffness="90000" damping="30" preload="900"/>
  <em:spring joint="cyl3_in_rocker" stiffness="3e+07" damping="228.64" preload="60"/>
  <em:contact name="cyl3_in_cam" joints="cyl3_in_valve cyl3_in_rocker" coefficients="-1 -1" cam_joint="camshaft_34_rot" cam_file="../torques/cam_intake.csv" cam_phase="175" cam_scale="1.5" stiffness="1.77778e+08" damping="680.414"/>
  <em:contact name="cyl3_in_seat" joints="cyl3_in_valve" coefficients="-1" stiffness="3e+08" damping="5027.92"/>
  <em:spring joint="cyl3_ex_valve" stiffness="90000" damping="30" preload="900"/>
  <em:spring joint="cyl3_ex_rocker" stiffness="3e+07" damping="227.162" preload="60"/>
  <em:contact name="cyl3_ex_cam" joints="cyl3_ex_valve cyl3_ex_rocker" coefficients="-1 -1" cam_joint="camshaft_34_rot" cam_file="../torques/cam_exhaust.csv" cam_phase="65" cam_scale="1.5" stiffness="1.77778e+08" damping="680.414"/>
  <em:contact name="cyl3_ex_seat" joints="cyl3_ex_valve" coefficients="-1" stiffness="3e+08" damping="4931.53"/>
  <em:load name="cyl3_ex_gas" joint="cyl3_ex_valve" angle_joint="camshaft_34_rot" file="../torques/gas_exhaust_{rpm}.csv" phase="120"/>
  <em:spring joint="cyl4_in_valve" stiffness="90000" damping="30" preload="900"/>
  <em:spring joint="cyl4_in_rocker" stiffness="3e+07" damping="228.64" preload="60"/>
  <em:contact name="cyl4_in_cam" joints="cyl4_in_valve cyl4_in_rocker" coefficients="-1 -1" cam_joint="camshaft_34_rot" cam_file="../torques/cam_intake.csv" cam_phase="355" cam_scale="1.5" stiffness="1.77778e+08" damping="680.414"/>
  <em:contact name="cyl4_in_seat" joints="cyl4_in_valve" coefficients="-1" stiffness="3e+08" damping="5027.92"/>
  <em:spring joint="cyl4_ex_valve" stiffness="90000" damping="30" preload="900"/>
  <em:spring joint="cyl4_ex_rocker" stiffness="3e+07" damping="227.162" preload="60"/>
  <em:contact name="cyl4_ex_cam" joints="cyl4_ex_valve cyl4_ex_rocker" coefficients="-1 -1" cam_joint="camshaft_34_rot" cam_file="../torques/cam_exhaust.csv" cam_phase="245" cam_scale="1.5" stiffness="1.77778e+08" damping="680.414"/>
  <em:contact name="cyl4_ex_seat" joints="cyl4_ex_valve" coefficients="-1" stiffness="3e+08" damping="4931.53"/>
  <em:load name="cyl4_ex_gas" joint="cyl4_ex_valve" angle_joint="camshaft_34_rot" file="../torques/gas_exhaust_{rpm}.csv" phase="300"/>
  <em:spring joint="cyl5_in_valve" stiffness="90000" damping="30" preload="900"/>
  <em:spring joint="cyl5_in_rocker" stiffness="3e+07" damping="228.64" preload="60"/>
  <em:contact name="cyl5_in_cam" joints="cyl5_in_valve cyl5_in_rocker" coefficients="-1 -1" cam_joint="camshaft_56_rot" cam_file="../torques/cam_intake.csv" cam_phase="115" cam_scale="1.5" stiffness="1.77778e+08" damping="680.414"/>
  <em:contact name="cyl5_in_seat" joints="cyl5_in_valve" coefficients="-1" stiffness="3e+08" damping="5027.92"/>
  <em:spring joint="cyl5_ex_valve" stiffness="90000" damping="30" preload="900"/>
  <em:spring joint="cyl5_ex_rocker" stiffness="3e+07" damping="227.162" preload="60"/>
  <em:contact name="cyl5_ex_cam" joints="cyl5_ex_valve cyl5_ex_rocker" coefficients="-1 -1" cam_joint="camshaft_56_rot" cam_file="../torques/cam_exhaust.csv" cam_phase="5" cam_scale="1.5" stiffness="1.77778e+08" damping="680.414"/>
  <em:contact name="cyl5_ex_seat" joints="cyl5_ex_valve" coefficients="-1" stiffness="3e+08" damping="4931.53"/>
  <em:load name="cyl5_ex_gas" joint="cyl5_ex_valve" angle_joint="camshaft_56_rot" file="../torques/gas_exhaust_{rpm}.csv" phase="60"/>
  <em:spring joint="cyl6_in_valve" stiffness="90000" damping="30" preload="900"/>
  <em:spring joint="cyl6_in_rocker" stiffness="3e+07" damping="228.64" preload="60"/>
  <em:contact name="cyl6_in_cam" joints="cyl6_in_valve cyl6_in_rocker" coefficients="-1 -1" cam_joint="camshaft_56_rot" cam_file="../torques/cam_intake.csv" cam_phase="235" cam_scale="1.5" stiffness="1.77778e+08" damping="680.414"/>
  <em:contact name="cyl6_in_seat" joints="cyl6_in_valve" coefficients="-1" stiffness="3e+08" damping="5027.92"/>
  <em:spring joint="cyl6_ex_valve" stiffness="90000" damping="30" preload="900"/>
  <em:spring joint="cyl6_ex_rocker" stiffness="3e+07" damping="227.162" preload="60"/>
  <em:contact name="cyl6_ex_cam" joints="cyl6_ex_valve cyl6_ex_rocker" coefficients="-1 -1" cam_joint="camshaft_56_rot" cam_file="../torques/cam_exhaust.csv" cam_phase="125" cam_scale="1.5" stiffness="1.77778e+08" damping="680.414"/>
  <em:contact name="cyl6_ex_seat" joints="cyl6_ex_valve" coefficients="-1" stiffness="3e+08" damping="4931.53"/>
  <em:load name="cyl6_ex_gas" joint="cyl6_ex_valve" angle_joint="camshaft_56_rot" file="../torques/gas_exhaust_{rpm}.csv" phase="180"/>
  <!-- loads; a load's sign along its joint is its scale: loads oppose the rotation -->
  <em:load name="fip" joint="fip_rot" file="../torques/fip_{rpm}.csv" scale="-1"/>
  <em:load name="coolant" joint="coolant_rot" file="../torques/coolant_{rpm}.csv" scale="-1"/>
  <em:load name="compressor" joint="compressor_rot" mean="18" scale="1"><em:harmonic order="2" amplitude="25" phase="0"/><em:harmonic order="4" amplitude="7" phase="30"/></em:load>
  <em:load name="steering" joint="steering_rot" mean="4" scale="1"><em:harmonic order="10" amplitude="0.3" phase="0"/></em:load>
  <em:load name="camshaft_56_friction" joint="camshaft_56_rot" torque="-4"/>
  <em:load name="camshaft_34_friction" joint="camshaft_34_rot" torque="-4"/>
  <em:load name="camshaft_12_friction" joint="camshaft_12_rot" torque="-4"/>
  <em:drive joint="crank_rot" speed_rpm="1200" file="../torques/crank_speed_{rpm}.csv"/>
  <!-- initial state: nominal speeds; the gear train at its quasi-static equilibrium at t = 0 (static_gear_positions), the valves at theirs -->
  <em:initial joint="idler1_rot" position="0.000881362993" velocity="-94.2477796077"/>
  <em:initial joint="idler1_hub" position="2.15202386e-06"/>
  <em:initial joint="fip_rot" position="-0.00343081903" velocity="188.495559215"/>
  <em:initial joint="compressor_rot" position="0.00133793536" velocity="-157.079632679"/>
  <em:initial joint="coolant_rot" position="-0.00321057244" velocity="176.714586764"/>
  <em:initial joint="idler2_rot" position="-0.00170002426" velocity="75.3982236862"/>
  <em:initial joint="idler3_rot" position="0.00283257143" velocity="-78.5398163397"/>
  <em:initial joint="cam_rot" position="-0.00314493559" velocity="62.8318530718"/>
  <em:initial joint="steering_rot" position="0.00548857966" velocity="-157.079632679"/>
  <em:initial joint="camshaft_56_rot" position="-0.00319871735" velocity="62.8318530718"/>
  <em:initial joint="camshaft_34_rot" position="-0.00325086927" velocity="62.8318530718"/>
  <em:initial joint="camshaft_12_rot" position="-0.00327694523" velocity="62.8318530718"/>
  <em:initial joint="crank_rot" velocity="125.663706144"/>
  <em:initial joint="cyl1_in_valve" position="-2.60519137e-06" velocity="0"/>
  <em:initial joint="cyl1_in_rocker" position="1.94027069e-06"/>
  <em:initial joint="cyl1_ex_valve" position="-2.60519137e-06" velocity="0"/>
  <em:initial joint="cyl1_ex_rocker" position="1.94027069e-06"/>
  <em:initial joint="cyl2_in_valve" position="-2.60519137e-06" velocity="0"/>
  <em:initial joint="cyl2_in_rocker" position="1.94027069e-06"/>
  <em:initial joint="cyl2_ex_valve" position="0.0127845608" velocity="0.190466631"/>
  <em:initial joint="cyl2_ex_rocker" position="6.63536823e-05"/>
  <em:initial joint="cyl3_in_valve" position="0.013780395" velocity="-0.206304271"/>
  <em:initial joint="cyl3_in_rocker" position="6.9341185e-05"/>
  <em:initial joint="cyl3_ex_valve" position="-2.60519137e-06" velocity="0"/>
  <em:initial joint="cyl3_ex_rocker" position="1.94027069e-06"/>
  <em:initial joint="cyl4_in_valve" position="-2.60519137e-06" velocity="0"/>
  <em:initial joint="cyl4_in_rocker" position="1.94027069e-06"/>
  <em:initial joint="cyl4_ex_valve" position="0.000172309765" velocity="0.0686321531"/>
  <em:initial joint="cyl4_ex_rocker" position="2.85169293e-05"/>
  <em:initial joint="cyl5_in_valve" position="0.000131870798" velocity="-0.0685713103"/>
  <em:initial joint="cyl5_in_rocker" position="2.83956124e-05"/>
  <em:initial joint="cyl5_ex_valve" position="-2.60519137e-06" velocity="0"/>
  <em:initial joint="cyl5_ex_rocker" position="1.94027069e-06"/>
  <em:initial joint="cyl6_in_valve" position="0.00070228933" velocity="0.672545868"/>
  <em:initial joint="cyl6_in_rocker" position="3.0106868e-05"/>
  <em:initial joint="cyl6_ex_valve" position="0.00121947094" velocity="-0.917610804"/>
  <em:initial joint="cyl6_ex_rocker" position="3.16584128e-05"/>
</robot>
