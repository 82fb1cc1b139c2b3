"""An independent numpy implementation of the back-and-forth reference (docs/method.md §8),
the closed form the C++ `apfc::backAndForth` computes: the tests compare the two bit for
bit."""

import math

import numpy as np


def unit_move(tau: np.ndarray, Tm: float, Ta: float):
    """Position, velocity, acceleration of a rest-to-rest move of length 1 in time Tm.

    Accel phase 0 <= tau <= Ta with a(tau) = A (1 - cos(2 pi tau / Ta)) / 2
    = A sin^2(pi tau / Ta); cruise at Vc = 1 / (Tm - Ta) for Ta <= tau <= Tm - Ta; the
    decel phase is the accel phase mirrored in time, s(Tm - u) = 1 - s(u). A = 2 Vc / Ta,
    so that the speed gained over Ta, A Ta / 2, is Vc. Integrating from rest at 0:

        v(tau) = (A / 2) (tau - (Ta / 2 pi) sin(2 pi tau / Ta))
        s(tau) = (A / 2) (tau^2 / 2 - 2 (Ta / 2 pi)^2 sin^2(pi tau / Ta))

    (cos x - 1 = -2 sin^2(x/2), written so to avoid cancellation near tau = 0), which
    gives s(Ta) = Vc Ta / 2; the cruise adds Vc (Tm - 2 Ta) and the decel Vc Ta / 2 again,
    in total Vc (Tm - Ta) = 1.
    """
    Vc = 1.0 / (Tm - Ta)
    A = 2.0 * Vc / Ta
    c = Ta / (2.0 * math.pi)

    def accel(u):
        sin_half = np.sin(math.pi * u / Ta)
        s = 0.5 * A * (0.5 * u * u - 2.0 * c * c * sin_half * sin_half)
        v = 0.5 * A * (u - c * np.sin(2.0 * math.pi * u / Ta))
        a = A * sin_half * sin_half
        return s, v, a

    s = np.empty_like(tau)
    v = np.empty_like(tau)
    a = np.empty_like(tau)
    up = tau < Ta
    down = tau > Tm - Ta
    cruise = ~(up | down)
    s[up], v[up], a[up] = accel(tau[up])
    s_d, v_d, a_d = accel(Tm - tau[down])
    s[down], v[down], a[down] = 1.0 - s_d, v_d, -a_d
    s[cruise] = Vc * (0.5 * Ta + (tau[cruise] - Ta))
    v[cruise] = Vc
    a[cruise] = 0.0
    return s, v, a


def back_and_forth(start, amplitude, duration=2.2, dt=1e-3, accel_fraction=0.25):
    """(t, q, v, a): every joint out by amplitude in [0, T/2] and back in [T/2, T]."""
    start, amplitude = np.asarray(start, float), np.asarray(amplitude, float)
    steps = round(duration / dt)
    t = np.linspace(0.0, duration, steps + 1)
    Tm = 0.5 * duration
    Ta = accel_fraction * Tm
    out = t <= Tm
    back = ~out
    s, ds, dds = (np.empty_like(t) for _ in range(3))
    s[out], ds[out], dds[out] = unit_move(t[out], Tm, Ta)
    s_b, ds_b, dds_b = unit_move(t[back] - Tm, Tm, Ta)
    s[back], ds[back], dds[back] = 1.0 - s_b, -ds_b, -dds_b
    return (t, start[None, :] + s[:, None] * amplitude[None, :],
            ds[:, None] * amplitude[None, :], dds[:, None] * amplitude[None, :])
