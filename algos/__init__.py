"""RLlib algorithms of the paper (DDPG with adaptive exploration and modified HER) and its baselines (SAC, A3C).

Knows nothing of the biped: env facts are read from ``info`` under documented keys.
"""
