"""Check the payload split of docs/method.md (4) on a Panda against Pinocchio, independently.

    python examples/payload_split.py

Appends a 1.5 kg payload (isotropic inertia 0.02 kg m^2, 5 cm below the tool point) with
pinocchio's own API and compares its mass matrix, gravity and inverse dynamics with
H_R + m H_m + I H_I, D_R + m D_m and Y_R + m Y_m + I Y_I.
"""

import numpy as np
import pinocchio as pin

import apfc

robot = apfc.robot.builtin.load("panda", payload_offset=(0.0, 0.0, 0.05))
mass, inertia = 1.5, 0.02
model = robot.augmented_model(mass, inertia)
data = model.createData()

rng = np.random.default_rng(0)
q = pin.randomConfiguration(model, -np.ones(robot.nq), np.ones(robot.nq))
v, a = rng.normal(size=robot.nv), rng.normal(size=robot.nv)

terms = robot.terms(q, v)
H = pin.crba(model, data, q)
H = np.triu(H) + np.triu(H, 1).T
Y_R, Y_m, Y_I = robot.regressors(q, v, vr=v, ar=a)
print(f"{robot}")
print(f"|H - (H_R + m H_m + I H_I)|    = {np.abs(H - terms.H(mass, inertia)).max():.2e}")
print(f"|D - (D_R + m D_m)|            = "
      f"{np.abs(pin.computeGeneralizedGravity(model, data, q) - terms.D(mass)).max():.2e}")
print(f"|rnea - (Y_R + m Y_m + I Y_I)| = "
      f"{np.abs(pin.rnea(model, data, q, v, a) - (Y_R + mass * Y_m + inertia * Y_I)).max():.2e}")
print(f"|C_I| (zero only for planar-rotation arms such as a SCARA) = {np.abs(terms.C_I).max():.3f}")
