<?xml version="1.0"?>
<!-- A small test hand with coupled joints, written for hhm's tests (CC0, no meshes).
     Index: abduction, MCP flexion, PIP mimics MCP, DIP mimics PIP (a chain of mimics).
     Thumb: rotation, flexion, distal mimics flexion. Units: metres, radians. -->
<robot name="coupled_hand">
  <link name="palm"/>
  <!-- thumb -->
  <link name="thumb_base"/>
  <joint name="thumb_rot" type="revolute">
    <parent link="palm"/><child link="thumb_base"/>
    <origin xyz="0.025 0.035 0.03" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.2" upper="1.6" effort="1" velocity="1"/>
  </joint>
  <link name="thumb_prox"/>
  <joint name="thumb_flex" type="revolute">
    <parent link="thumb_base"/><child link="thumb_prox"/>
    <origin xyz="0 0 0.03" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.3" upper="1.2" effort="1" velocity="1"/>
  </joint>
  <link name="thumb_dist"/>
  <joint name="thumb_distal" type="revolute">
    <parent link="thumb_prox"/><child link="thumb_dist"/>
    <origin xyz="0 0 0.035" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="1.3" effort="1" velocity="1"/>
    <mimic joint="thumb_flex" multiplier="0.9" offset="0.1"/>
  </joint>
  <link name="thumb_tip"/>
  <joint name="thumb_tip_joint" type="fixed">
    <parent link="thumb_dist"/><child link="thumb_tip"/>
    <origin xyz="0 0 0.03" rpy="0 0 0"/>
  </joint>
  <!-- index -->
  <link name="index_base"/>
  <joint name="index_abd" type="revolute">
    <parent link="palm"/><child link="index_base"/>
    <origin xyz="0 0.02 0.08" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.3" upper="0.3" effort="1" velocity="1"/>
  </joint>
  <link name="index_prox"/>
  <joint name="index_mcp" type="revolute">
    <parent link="index_base"/><child link="index_prox"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="1.6" effort="1" velocity="1"/>
  </joint>
  <link name="index_mid"/>
  <joint name="index_pip" type="revolute">
    <parent link="index_prox"/><child link="index_mid"/>
    <origin xyz="0 0 0.045" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="1.5" effort="1" velocity="1"/>
    <mimic joint="index_mcp" multiplier="1.0" offset="0"/>
  </joint>
  <link name="index_dist"/>
  <joint name="index_dip" type="revolute">
    <parent link="index_mid"/><child link="index_dist"/>
    <origin xyz="0 0 0.028" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="1.0" effort="1" velocity="1"/>
    <mimic joint="index_pip" multiplier="0.7" offset="0.05"/>
  </joint>
  <link name="index_tip"/>
  <joint name="index_tip_joint" type="fixed">
    <parent link="index_dist"/><child link="index_tip"/>
    <origin xyz="0 0 0.022" rpy="0 0 0"/>
  </joint>
</robot>
