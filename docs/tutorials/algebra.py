# ---
# jupyter:
#   jupytext:
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # The algebra and its interop
#
# `dqhybrid.algebra` works on float64 arrays whose last axis holds the eight components of a
# dual quaternion, `[w, x, y, z, w', x', y', z']` (DQ Robotics' `vec8`); every other axis is a
# batch axis. This tutorial builds poses, composes them, takes logarithms that keep the sign of
# the double cover, interpolates, and converts to and from 4×4 matrices, scipy's
# `RigidTransform` and `dqrobotics.DQ`. The conventions behind each call are on the
# Conventions page.

# %%
import numpy as np

from dqhybrid import algebra as A

np.set_printoptions(precision=4, suppress=True)

# A rotation of 90 degrees about z, then 1 m along x (translation given in the world frame).
q = A.quat_from_axis_angle([0, 0, 1], np.pi / 2)
x = A.from_rotation_translation(q, [1.0, 0.0, 0.0])
x, A.is_unit(x)

# %% [markdown]
# The two translation conventions differ by where `p` is expressed: `frame="world"`
# (the default, `x = r + ε ½ p r`) or `frame="body"` (`x = r + ε ½ r p`).

# %%
xb = A.from_rotation_translation(q, [1.0, 0.0, 0.0], frame="body")
A.translation(x), A.translation(xb), A.translation(xb, frame="body")

# %% [markdown]
# ## Batches and products
#
# Everything broadcasts over leading axes: here 1000 random unit dual quaternions, composed with
# their inverses.

# %%
from dqhybrid.testing import random_unit_dual_quaternions

rng = np.random.default_rng(0)
X = random_unit_dual_quaternions(rng, (1000,))
I = A.mul(X, A.inv(X))
X.shape, float(np.abs(I - A.IDENTITY).max())

# %% [markdown]
# ## The double cover: `x` and `-x` are the same pose
#
# A unit dual quaternion and its negative describe the same rigid motion, yet the algebra keeps
# them apart: the group logarithm of `-x` is not that of `x`, and `exp(log(-x))` returns `-x`.
# That is what lets a controller see on which side of the cover the error lies.

# %%
x0 = A.from_rotation_translation(A.quat_from_axis_angle([0, 0, 1], 3.0), [1, 0, 0], frame="body")
print("log(x0) =", A.log(x0))
print("log(-x0) =", A.log(-x0))
print("exp(log(-x0)) + x0 ~ 0:", float(np.abs(A.exp(A.log(-x0)) + x0).max()))
print("same matrix:", np.allclose(A.as_matrix(x0), A.as_matrix(-x0)))
print("eta (scalar part) of x0 and -x0:", x0[0], -x0[0])

# %% [markdown]
# ## Screw interpolation (ScLERP)

# %%
import matplotlib.pyplot as plt

s = np.linspace(0, 1, 11)
path = A.sclerp(A.IDENTITY, x, s)
p = A.translation(path)
fig, ax = plt.subplots(figsize=(4.5, 3.5))
ax.plot(p[:, 0], p[:, 1], "o-")
for pk, xk in zip(p, path):
    R = A.quat_as_matrix(A.rotation(xk))
    ax.arrow(pk[0], pk[1], 0.15 * R[0, 0], 0.15 * R[1, 0], head_width=0.03, color="C1")
ax.set_xlabel("x (m)")
ax.set_ylabel("y (m)")
ax.set_title("ScLERP from the identity to x (orange: the body x axis)")
ax.set_aspect("equal")
plt.show()

# %% [markdown]
# ## Interop: matrices, scipy and DQ Robotics

# %%
T = A.as_matrix(x)
print(T)
print("back from the matrix:", np.allclose(A.from_matrix(T), x))

rt = A.to_rigid_transform(x)  # scipy.spatial.transform.RigidTransform
print(rt.as_matrix().round(4))
print("back from scipy:", np.allclose(A.from_rigid_transform(rt), x))

# %% [markdown]
# A matrix (and scipy's `RigidTransform`) holds the pose, not the sign: converting `-x` and back
# gives `x`. Keep the dual quaternion when the side of the cover matters.

# %%
print("-x through a matrix comes back as +x:", np.allclose(A.from_matrix(A.as_matrix(-x)), x))

# %%
dq = A.to_dqrobotics(x)  # a dqrobotics.DQ (needs the dqrobotics package)
print(type(dq).__name__, dq)
print("back from DQ Robotics:", np.allclose(A.from_dqrobotics(dq), x))
