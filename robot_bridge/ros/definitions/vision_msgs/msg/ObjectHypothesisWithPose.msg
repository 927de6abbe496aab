# vision_msgs/ObjectHypothesisWithPose, ROS 1 layout: a numeric class id (a lookup into
# the detector's label list), its confidence in [0, 1] and the pose it implies.
int64 id
float64 score
geometry_msgs/PoseWithCovariance pose
