<!-- A planar two-finger test hand in MJCF with a joint equality (written for hhm's tests, CC0).
     Index: i2 = 0.1 + 0.5 * i1. Units: metres, radians. -->
<mujoco model="coupled_planar">
  <compiler angle="radian"/>
  <worldbody>
    <body name="palm">
      <body name="thumb_l1" pos="0.03 0.04 0.02">
        <joint name="t1" type="hinge" axis="0 1 0" range="0 1.5"/>
        <geom type="capsule" size="0.005" fromto="0 0 0 0 0 0.04"/>
        <body name="thumb_l2" pos="0 0 0.04">
          <joint name="t2" type="hinge" axis="0 1 0" range="0 1.5"/>
          <geom type="capsule" size="0.005" fromto="0 0 0 0 0 0.03"/>
          <site name="thumb_tip" pos="0 0 0.03"/>
        </body>
      </body>
      <body name="index_l1" pos="0 0.02 0.08">
        <joint name="i1" type="hinge" axis="0 1 0" range="0 1.5"/>
        <geom type="capsule" size="0.005" fromto="0 0 0 0 0 0.04"/>
        <body name="index_l2" pos="0 0 0.04">
          <joint name="i2" type="hinge" axis="0 1 0" range="0 0.6"/>
          <geom type="capsule" size="0.005" fromto="0 0 0 0 0 0.03"/>
          <site name="index_tip" pos="0 0 0.03"/>
        </body>
      </body>
    </body>
  </worldbody>
  <equality>
    <joint joint1="i2" joint2="i1" polycoef="0.1 0.5 0 0 0"/>
  </equality>
</mujoco>
