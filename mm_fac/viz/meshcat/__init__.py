"""The meshcat 3D view: a scene of terrain and robot, served live or written as a static page."""
