"""The simulation layer: the pymunk world, sensing, the Gymnasium envs, their wrappers and rendering.

Built on :mod:`vo_gym.core` only.
"""
