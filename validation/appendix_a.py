"""The thesis' analytic solution of the free linear pair (Appendix A), written out here.

Independent of the project's own linear analysis (engine_model/analytic.py, which builds the
matrices from Pinocchio) and of the peer: the thesis' reduced coordinates z = (y1, y2, d)
with the effective mass mc = I1 I2 / (I1 r2^2 + I2 r1^2),

    M z'' + C z' + K z = 0,  M = [[m1,0,0],[0,m2,0],[-mc,mc,mc]],
    C = [[c1,0,cm],[0,c2,-cm],[0,0,cm]],  K = [[k1,0,km],[0,k2,-km],[0,0,km]],

in first-order form A eta' + B eta = 0 (A = [[0,M],[M,C]], B = [[-M,0],[0,K]],
eta = (z', z)), solved by the eigen-decomposition of -A^-1 B from y = 0, d = 0 and the
mesh velocity mismatch d'(0) = r1 th1'(0) + r2 th2'(0).
"""
from __future__ import annotations

import numpy as np

# Thesis Table 2.1 (SI), written here from the thesis, not read from a model file.
TABLE_2_1 = dict(m1=0.75, m2=3.5, I1=0.0009, I2=0.022, r1=0.05181, r2=0.10362, k1=5e6,
                 k2=5e6, km=124091320.0, c1=500.0, c2=500.0, cm=1485.0)
OMEGA1_0, OMEGA2_0 = -125.664, 62.831      # rad/s: 1200 rpm (gear 1), 600 rpm (gear 2)


def appendix_a(t: np.ndarray, p: dict = TABLE_2_1, w1: float = OMEGA1_0,
               w2: float = OMEGA2_0) -> dict[str, np.ndarray]:
    """The free response at times t (s): y1, y2, d (m) and their rates (m/s)."""
    mc = p["I1"] * p["I2"] / (p["I1"] * p["r2"] ** 2 + p["I2"] * p["r1"] ** 2)
    M = np.array([[p["m1"], 0.0, 0.0], [0.0, p["m2"], 0.0], [-mc, mc, mc]])
    C = np.array([[p["c1"], 0.0, p["cm"]], [0.0, p["c2"], -p["cm"]], [0.0, 0.0, p["cm"]]])
    K = np.array([[p["k1"], 0.0, p["km"]], [0.0, p["k2"], -p["km"]], [0.0, 0.0, p["km"]]])
    Z = np.zeros((3, 3))
    A = np.block([[Z, M], [M, C]])
    B = np.block([[-M, Z], [Z, K]])
    lam, V = np.linalg.eig(-np.linalg.solve(A, B))
    eta0 = np.array([0.0, 0.0, p["r1"] * w1 + p["r2"] * w2, 0.0, 0.0, 0.0], complex)
    coef = np.linalg.solve(V, eta0)
    eta = np.real((np.exp(np.outer(np.asarray(t, float), lam)) * coef) @ V.T)
    names = ("y1_rate", "y2_rate", "d_rate", "y1", "y2", "d")
    return {name: eta[:, i] for i, name in enumerate(names)}
