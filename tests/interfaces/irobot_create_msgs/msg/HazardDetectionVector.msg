# An array of hazard detections.

std_msgs/Header header
HazardDetection[] detections
