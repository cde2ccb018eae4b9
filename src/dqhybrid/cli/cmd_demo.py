"""``dqhybrid demo``: a short closed-loop run printed as a table (no files written).

See ``docs/conventions.md``.
"""

from __future__ import annotations

import argparse

import numpy as np


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> argparse.ArgumentParser:
    p = sub.add_parser("demo", help="print a small demo of the dual-quaternion algebra")
    p.set_defaults(command="demo")
    return p


def run(args: argparse.Namespace) -> int:
    from dqhybrid import algebra as A

    x = A.from_rotation_translation(A.quat_from_axis_angle([0, 0, 1], 3.0), [1.0, 2.0, 3.0])
    print("pose x            =", np.array2string(x, precision=4))
    print("translation (ref) =", np.array2string(A.translation(x), precision=4))
    print("translation (body)=", np.array2string(A.translation(x, frame="body"), precision=4))
    print("log(x)            =", np.array2string(A.log(x), precision=4))
    print("exp(log(-x)) + x  =", np.array2string(A.exp(A.log(-x)) + x, precision=2))
    return 0
