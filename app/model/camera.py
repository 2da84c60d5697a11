"""Orbit camera in patient (RAS millimetre) space, with the standard anatomical views.

Pure numpy, no GL.  The camera orbits ``target`` at a distance derived from the scene radius and
``zoom``; ``azimuth`` 0 looks from the patient's front (anterior view), 90 from the patient's left,
180 from behind, 270 (= -90) from the right; ``elevation`` +90 looks down from above (superior).

Eye direction from the target: d = (-sin az·cos el, cos az·cos el, sin el).
The renderer uses :meth:`OrbitCamera.view_matrix` and :meth:`OrbitCamera.projection_matrix`
(OpenGL conventions, column vectors, right-handed eye space looking down -z).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from tagcast.errors import TagcastError

# (azimuth, elevation) in degrees.  Superior/inferior keep the anterior side at the top.
STANDARD_VIEWS: dict[str, tuple[float, float]] = {
    "anterior": (0.0, 0.0),
    "left": (90.0, 0.0),
    "posterior": (180.0, 0.0),
    "right": (-90.0, 0.0),
    "superior": (180.0, 90.0),
    "inferior": (0.0, -90.0),
}


@dataclass
class OrbitCamera:
    """An orbiting perspective (or orthographic) camera.

    Attributes: ``target`` (RAS mm), ``radius`` (scene bounding radius, mm), ``azimuth`` and
    ``elevation`` (degrees), ``zoom`` (>0; 1 frames the whole scene), ``pan`` (mm in the view
    plane, right/up), ``fov`` (vertical, degrees), ``orthographic``.
    """

    target: np.ndarray = field(default_factory=lambda: np.zeros(3))
    radius: float = 100.0
    azimuth: float = 0.0
    elevation: float = 0.0
    zoom: float = 1.0
    pan: np.ndarray = field(default_factory=lambda: np.zeros(2))
    fov: float = 30.0
    orthographic: bool = False

    @classmethod
    def framing(cls, affine: np.ndarray, shape, **kw) -> "OrbitCamera":
        """A camera centred on a volume's bounding box (voxel grid ``shape`` through ``affine``)."""
        corners = np.array([[i, j, k, 1.0] for i in (-0.5, shape[0] - 0.5)
                            for j in (-0.5, shape[1] - 0.5) for k in (-0.5, shape[2] - 0.5)])
        world = (np.asarray(affine, float) @ corners.T).T[:, :3]
        lo, hi = world.min(0), world.max(0)
        return cls(target=(lo + hi) / 2, radius=float(np.linalg.norm(hi - lo) / 2), **kw)

    def set_view(self, name: str) -> None:
        """Jump to a standard anatomical view (also resets zoom and pan)."""
        try:
            self.azimuth, self.elevation = STANDARD_VIEWS[name]
        except (KeyError, TypeError):
            raise TagcastError(f"unknown view {name!r}; use one of {', '.join(STANDARD_VIEWS)}") from None
        self.zoom = 1.0
        self.pan = np.zeros(2)

    # ---- frame ----------------------------------------------------------------------------
    def _basis(self):
        az, el = math.radians(self.azimuth), math.radians(self.elevation)
        d = np.array([-math.sin(az) * math.cos(el), math.cos(az) * math.cos(el), math.sin(el)])
        up = np.array([math.sin(az) * math.sin(el), -math.cos(az) * math.sin(el), math.cos(el)])
        right = np.cross(-d, up)  # forward = -d
        return d, up, right

    @property
    def distance(self) -> float:
        """Eye–target distance that frames the scene radius at zoom 1."""
        return self.radius / math.sin(math.radians(self.fov) / 2) / max(self.zoom, 1e-6)

    def eye(self) -> np.ndarray:
        d, up, right = self._basis()
        centre = self.target + right * self.pan[0] + up * self.pan[1]
        return centre + d * self.distance

    def key(self) -> tuple:
        """Everything the picture depends on, as a hashable tuple (equal keys: the same view)."""
        return (tuple(np.round(self.target, 6)), self.radius, self.azimuth, self.elevation,
                self.zoom, tuple(np.round(self.pan, 6)), self.fov, self.orthographic)

    def view_matrix(self) -> np.ndarray:
        """4×4 world→eye matrix."""
        d, up, right = self._basis()
        eye = self.eye()
        m = np.eye(4)
        m[0, :3], m[1, :3], m[2, :3] = right, up, d
        m[:3, 3] = -m[:3, :3] @ eye
        return m

    def projection_matrix(self, aspect: float) -> np.ndarray:
        """4×4 eye→clip matrix for width/height ``aspect`` (a finite number above 0)."""
        if not (isinstance(aspect, (int, float, np.number)) and math.isfinite(aspect) and aspect > 0):
            raise TagcastError(f"camera: aspect ratio must be a positive number, got {aspect!r} "
                               "(a view of zero width or height has no projection)")
        dist = self.distance
        near = max(dist - 2.5 * self.radius, dist * 1e-3)
        far = dist + 2.5 * self.radius
        if self.orthographic:
            h = self.radius / max(self.zoom, 1e-6)
            w = h * aspect
            m = np.diag([1 / w, 1 / h, -2 / (far - near), 1.0])
            m[2, 3] = -(far + near) / (far - near)
            return m
        f = 1.0 / math.tan(math.radians(self.fov) / 2)
        m = np.zeros((4, 4))
        m[0, 0], m[1, 1] = f / aspect, f
        m[2, 2] = (far + near) / (near - far)
        m[2, 3] = 2 * far * near / (near - far)
        m[3, 2] = -1.0
        return m

    # ---- interaction ----------------------------------------------------------------------
    def orbit(self, d_azimuth: float, d_elevation: float) -> None:
        """Turn by degrees; elevation is clamped to ±90."""
        self.azimuth = (self.azimuth + d_azimuth + 180.0) % 360.0 - 180.0
        self.elevation = float(np.clip(self.elevation + d_elevation, -90.0, 90.0))

    def pan_by(self, dx: float, dy: float) -> None:
        """Pan by a fraction of the view height (dx right, dy up)."""
        scale = 2 * self.radius / max(self.zoom, 1e-6)
        # further than 100 scene radii the scene is long out of view; the clamp keeps it finite
        limit = 100.0 * self.radius
        self.pan = np.clip(self.pan + np.clip(np.array([dx, dy], float), -1e6, 1e6) * scale, -limit, limit)

    def zoom_by(self, factor: float) -> None:
        self.zoom = float(np.clip(self.zoom * factor, 0.05, 50.0))
