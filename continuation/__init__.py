"""A general numerical-continuation engine for ODE vector fields ``f(x, p)``.

Knows nothing about any application: equilibrium branches, folds, Hopf and branch points,
two-parameter fold and Hopf curves with codimension-2 points, and periodic orbits by
orthogonal collocation. Imports only the standard library, numpy and scipy.
"""
