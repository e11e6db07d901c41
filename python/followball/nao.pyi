# Type stubs of followball.nao (native: followball._followball._nao).
from typing import Optional, Sequence

BALL_RADIUS: float

class BallGate:
    yaw: float
    pitch: float
    margin: float
    min_fill: float
    min_fill_border: float
    max_fill: float
    max_extra: float
    faint_max_disc: float
    def __init__(self, model: str = "v3", width: int = 640, height: int = 480, yaw: float = 0.0,
                 pitch: float = 0.0, camera: str = "top", imu: Sequence[float] = (),
                 margin: float = 0.08) -> None: ...
    def check(self, x: float, y: float, n: int, at_border: bool = False) -> Optional[str]: ...
    def check_faint(self, x: float, y: float) -> Optional[str]: ...
    def ground(self, x: float, y: float) -> Optional[tuple[float, float]]: ...
