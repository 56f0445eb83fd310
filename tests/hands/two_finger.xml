<!-- A minimal MJCF hand for tests: a thumb and an index finger of two hinges each. -->
<mujoco model="two_finger">
  <compiler angle="radian"/>
  <worldbody>
    <body name="palm" pos="0 0 0">
      <body name="th1" pos="0 0.03 0">
        <joint name="th_j1" type="hinge" axis="1 0 0" range="-1 1" limited="true"/>
        <geom type="capsule" fromto="0 0 0 0 0.04 0" size="0.005"/>
        <body name="th2" pos="0 0.04 0">
          <joint name="th_j2" type="hinge" axis="1 0 0" range="0 1.5" limited="true"/>
          <geom type="capsule" fromto="0 0 0 0 0.03 0" size="0.005"/>
          <site name="th_tip" pos="0 0.03 0"/>
        </body>
      </body>
      <body name="if1" pos="0 0 0.08">
        <joint name="if_j1" type="hinge" axis="0 1 0" range="0 1.5" limited="true"/>
        <geom type="capsule" fromto="0 0 0 0 0 0.05" size="0.005"/>
        <body name="if2" pos="0 0 0.05">
          <joint name="if_j2" type="hinge" axis="0 1 0" range="0 1.5" limited="true"/>
          <geom type="capsule" fromto="0 0 0 0 0 0.04" size="0.005"/>
          <site name="if_tip" pos="0 0 0.04"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
