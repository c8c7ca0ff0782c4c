"""Reduced nonlinear ground-dynamics model of a high-speed UAV.

Owns the physics: the parameter set, the constitutive laws (oleo strut, tyres, aerodynamics,
fin, thrust), the equations of motion, the straight-run trim and a time-domain simulator.
Imports numpy and scipy only; hands out plain callables to the continuation engine.
"""
