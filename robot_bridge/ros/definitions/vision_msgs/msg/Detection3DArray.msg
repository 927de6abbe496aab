# vision_msgs/Detection3DArray, ROS 1 layout (vision_msgs 0.0.x, melodic/noetic).
# One frame's 3D detections.
Header header
Detection3D[] detections
