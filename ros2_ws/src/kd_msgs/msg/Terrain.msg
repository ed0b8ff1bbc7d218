# Terrain: an ordered list of convex surfaces (world frame).
Surface[] surfaces
