"""Identification from a real arm's log (docs/identification.md): the excitation motion
(`excitation.design`), the static friction fits (`stribeck`), and the joint fit of the
friction and the payload with standard errors (`fit.identify`)."""

from apfc.identify.fit import Identification, identify, payload_least_squares

__all__ = ["Identification", "identify", "payload_least_squares"]
