# vision_msgs/Detection3D, ROS 1 layout: the hypotheses of one detected object,
# its box and (optionally, may be empty) the points it was found in.
Header header
ObjectHypothesisWithPose[] results
BoundingBox3D bbox
sensor_msgs/PointCloud2 source_cloud
