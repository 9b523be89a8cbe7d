"""gustwind: a PyBullet biped walking in Ornstein-Uhlenbeck wind, as a Gymnasium env.

Importing this package registers ``gustwind/GustyBiped-v0`` with Gymnasium. It imports
numpy, gymnasium and pybullet only, never ray, torch or mlflow.
"""
