# A convex planar contact surface (thesis eq. (13)).
string name                            # unique inside its terrain
geometry_msgs/Point[] vertices         # >= 3 coplanar vertices [m], world frame, counter-clockwise seen from above
float64 friction                       # Coulomb friction coefficient mu [-], >= 0
