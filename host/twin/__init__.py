"""The twin: a simulated ALEX (plant, terrain courses, parameters).

plant.py holds the physics, courses.py the terrain, params.py the parameter
file. docs/twin.md describes the equations and the file formats.
"""
