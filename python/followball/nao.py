"""followball.nao: the Nao's camera geometry, for a perception component in Python. The C++
BallPerception's own code (fb/nao/ball_gate.hpp), so both refuse the same blobs:

    from followball import nao
    gate = nao.BallGate(model="v3", width=640, height=480, yaw=0.0, pitch=0.3, camera="top",
                        imu=(0.0, 0.1))          # where the camera looked when the frame was taken
    gate.check(0.1, 0.4, 300)    # None: it can be the ball; else "above_horizon", "too_small",
                                 # "too_large" (x, y in [-1, 1] as BallPerception/x, y; n pixels)
    gate.ground(0.1, 0.4)        # (x, y) m on the ground, robot frame (x forward, y left), or
                                 # None when that ray meets no ground

model is Camera/model's value ("v3", "v4", "v6"), camera Camera/active's, yaw and pitch the
HeadYaw/HeadPitch positions, imu IMU/angles (roll, pitch; missing or implausible: level); margin
the rad of error allowed in the ray (joint lag, sway). A bad value raises
followball.InvalidArgument naming it.
"""
from ._followball import _nao

BallGate = _nao.BallGate
BALL_RADIUS = _nao.BALL_RADIUS  # m: the SPL ball, 65 mm

__all__ = ["BallGate", "BALL_RADIUS"]
