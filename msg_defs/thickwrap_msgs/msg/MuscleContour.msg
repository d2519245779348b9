# Contour of one thick muscle strand [m]: in the shoulder plane (z = 0) for a planar model,
# in 3-D (the plane of the strand at each point) for a 3-D one.
# Points run from the origin O to the insertion I.
std_msgs/Header header
string name
geometry_msgs/Point[] centerline
geometry_msgs/Point[] outer_boundary   # boundary away from the surface
geometry_msgs/Point[] inner_boundary   # boundary on the surface side
