# vision_msgs/BoundingBox3D: the box centre and its size along the box axes (metres).
geometry_msgs/Pose center
geometry_msgs/Vector3 size
