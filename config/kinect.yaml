# The Kinect's pose in base: the one place it is set. The bringup and the launch file give
# this file to vision, skeleton_publisher and arm_planner (after their own; the planner
# keeps the arm out of the camera's view of the person where it can), and the launch file's
# static transform base -> kinect is read from it, so what RViz shows, what the simulated
# camera sees and what vision assumes cannot drift apart. On a real robot, put the
# calibrated pose of your camera here. Frame kinect: x out of the lens, y to the camera's
# left, z up; rpy is fixed-axis roll, pitch, yaw (rad), as in URDF.
/**:
  ros__parameters:
    kinect_translation: [0.10, 0.0, 0.80]   # on Baxter's head, 0.8 m above the base
    kinect_rpy: [0.0, 0.25, 0.0]            # tilted 0.25 rad down
    kinect_frame: kinect
