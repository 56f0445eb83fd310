# The Allegro Hand's ROS 2 driver takes its 16 positions in joint order 0.0 to 15.0
# (index, middle, ring, thumb); hhm's Allegro lists the thumb first. Same names, the
# driver's order: hhm serve --pair hands/paradigmatic_allegro.yaml --ros2-output TOPIC
#   --ros2-names hands/ros2/allegro_driver.yaml
joints:
  joint_0.0: "joint_0.0"
  joint_1.0: "joint_1.0"
  joint_2.0: "joint_2.0"
  joint_3.0: "joint_3.0"
  joint_4.0: "joint_4.0"
  joint_5.0: "joint_5.0"
  joint_6.0: "joint_6.0"
  joint_7.0: "joint_7.0"
  joint_8.0: "joint_8.0"
  joint_9.0: "joint_9.0"
  joint_10.0: "joint_10.0"
  joint_11.0: "joint_11.0"
  joint_12.0: "joint_12.0"
  joint_13.0: "joint_13.0"
  joint_14.0: "joint_14.0"
  joint_15.0: "joint_15.0"
