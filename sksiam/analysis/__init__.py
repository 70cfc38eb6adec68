"""Data analysis: how far apart are the gesture classes?

Estimators of the Kullback-Leibler divergence between two samples, and the
matrix of divergences between the normal gestures of two tasks that Li et al.
(2022, Fig. 2b) use to argue that the same gesture is alike across tasks.
"""

from ._divergence import gaussian_kl_divergence, gesture_kl_matrix, knn_kl_divergence

__all__ = ["gaussian_kl_divergence", "gesture_kl_matrix", "knn_kl_divergence"]
