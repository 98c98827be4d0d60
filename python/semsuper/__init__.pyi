# Type stubs of the semsuper Python module (docs/python.md has the details: shapes, units,
# copies). Arrays are numpy arrays; "tracks" are dicts of arrays (see Tracks below).
from __future__ import annotations

import os
from typing import Any, Dict, Iterator, List, Optional, Sequence, Tuple, TypedDict, Union

import numpy as np
import numpy.typing as npt

__version__: str

PathLike = Union[str, os.PathLike[str]]

class NoDeviceError(RuntimeError):
    """No usable Vulkan device; the message says what is missing and what to install."""

class Tracks(TypedDict, total=False):
    frame_ids: npt.NDArray[np.int64]  # (F,) ascending
    point_ids: npt.NDArray[np.int64]  # (P,) ascending
    xy: npt.NDArray[np.float32]  # (F, P, 2) pixels
    visible: npt.NDArray[np.bool_]  # (F, P)
    xyz: npt.NDArray[np.float32]  # (F, P, 3) camera frame, metres; NaN where unknown
    boundary_distance_px: npt.NDArray[np.float32]  # (P,) when known
    surfel: npt.NDArray[np.int64]  # (P,) followed points: the surfel bound (-1: none)
    last_surfel: npt.NDArray[np.int64]  # (P,) the surfel followed at the end

class ClassInfo(TypedDict):
    id: int
    name: str
    color: Tuple[int, int, int]
    role: str  # "background" | "tissue" | "tool"

class Device:
    """A Vulkan device: lavapipe by default, else by index or part of its name
    (as `semsuper --device`, SEMSUPER_DEVICE)."""

    def __init__(self, name: Optional[str] = None, validation: bool = False) -> None: ...
    @property
    def name(self) -> str: ...
    @property
    def info(self) -> Dict[str, Any]: ...
    @property
    def validation_messages(self) -> List[str]: ...

def devices(validation: bool = False) -> List[str]:
    """Every device the Vulkan loader reports, "index: name (type)", as `semsuper info` lists them."""

def default_device() -> Device:
    """The device used where none is given (opened on first use, kept by the module)."""

class Camera:
    """Pinhole intrinsics in pixels and the image size."""

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int
    depth_scale_m: float
    baseline_m: Optional[float]
    def __init__(self, fx: float, fy: float, cx: float, cy: float, width: int, height: int,
                 depth_scale_m: float = 0.001, baseline_m: Optional[float] = None) -> None: ...
    @property
    def K(self) -> npt.NDArray[np.float64]: ...  # (3, 3)

def read_camera(path: PathLike) -> Camera: ...
def write_camera(path: PathLike, camera: Camera) -> None: ...
def camera_preset(name: str) -> Camera: ...

class FrameResult:
    """One frame's result: the fields of summary.json's per-frame entries."""

    frame: int
    id: int
    status: str  # initialised | tracked | too_few_correspondences | non_finite | no_valid_pixels | empty_model
    lm_iterations: int
    evaluations: int
    cost_before: float
    cost_after: float
    icp_cost: float
    morph_cost: float
    render_cost: float
    regulariser_cost: float
    flow_cost: float
    flow_residuals: int
    flow_pixels: int
    flow_class_shift_px: float
    flow_problem: str  # only when the frame had no flow
    solves: int
    cg_iterations: int
    correspondences: int
    surfels: int
    nodes: int
    added: int
    deleted: int
    merged: int
    dispatches: int
    wall_ms: Dict[str, float]
    gpu_ms: Dict[str, float]
    trace: List[Dict[str, Any]]  # the solver's trials (`semsuper track --trace`)
    def as_dict(self) -> Dict[str, Any]: ...
    def __getattr__(self, name: str) -> Any: ...

class Tracker:
    """The per-frame tracker. `params`: any parameter of `semsuper track --help-params` by its
    dotted name, applied after the method's preset and `config` (as --set). `classes`: the
    class table (e.g. Dataset.classes): pixels of tool-role classes are excluded; default the
    native default table (background, tissue, tool)."""

    def __init__(self, camera: Camera, method: str = "semantic-super",
                 config: Optional[PathLike] = None, params: Optional[Dict[str, Any]] = None,
                 device: Optional[Device] = None,
                 classes: Optional[List[ClassInfo]] = None) -> None: ...
    def track(self, depth: npt.NDArray[np.float32], rgb: npt.NDArray[Any],
              labels: Optional[npt.NDArray[Any]] = None,
              probabilities: Optional[npt.NDArray[np.float32]] = None,
              mask: Optional[npt.NDArray[Any]] = None,
              frame_id: Optional[int] = None) -> FrameResult:
        """depth float32 (H, W) metres (0 = missing); rgb uint8 or float32 (H, W, 3) (float:
        linear 0-1); labels uint8 / uint16 (H, W); probabilities float32 (C, H, W), C <= 8;
        mask bool / uint8 (H, W), true = excluded."""
    def surfels(self) -> Dict[str, npt.NDArray[Any]]:
        """positions, normals, colours (N, 3); radii, confidence, last_seen (N,); labels (N,)
        uint8 (255: no scores); scores (N, C); ids (N,) int64; node_ids, weights (N, 4)."""
    def graph(self) -> Dict[str, Any]:
        """positions (M, 3), radii (M,), edges (E, 2), edge_weights (E,), triangles (T, 3),
        triangle_areas (T,), labels (M,) on semantic graphs, step_px."""
    def bind(self, points_xy: npt.ArrayLike,
             max_distance_m: Optional[float] = None) -> npt.NDArray[np.int64]:
        """Surfel ids for pixels (N, 2) of the last frame; -1 where nothing is in reach
        (default reach 1 cm times the scene scale)."""
    def project(self, ids: npt.ArrayLike) -> npt.NDArray[np.float32]:
        """(N, 2) pixel positions of surfels now; NaN where a surfel was deleted."""
    @property
    def params(self) -> Dict[str, Any]: ...  # in use: scene scale resolved, lengths scaled
    @property
    def config_json(self) -> str: ...  # repeats the run (as config.json)
    @property
    def method(self) -> str: ...
    @property
    def camera(self) -> Camera: ...
    @property
    def classes(self) -> List[ClassInfo]: ...
    @property
    def frame_count(self) -> int: ...
    @property
    def device(self) -> Device: ...

def param_names() -> List[str]: ...
def param_help() -> Dict[str, Tuple[str, str]]: ...  # name -> (type, help)
def method_names() -> List[str]: ...
def method_params(method: str = "semantic-super", config: Optional[PathLike] = None,
                  params: Optional[Dict[str, Any]] = None) -> Dict[str, Any]: ...

class TrackFollower:
    """Ground-truth points bound and predicted as `semsuper track` writes tracks.json.
    `every_frame=True`: points of the user's choosing (each at its query frame only), predicted
    on every frame with xyz and their surfels, as `semsuper track --points` does."""

    def __init__(self, ground_truth: Union[Tracks, PathLike], every_frame: bool = False) -> None: ...
    def update(self, tracker: Tracker, ground_truth: Union[Tracks, PathLike],
               frame_id: int) -> None: ...
    @property
    def predicted(self) -> Tracks: ...
    @property
    def no_motion(self) -> Tracks: ...
    @property
    def unbound(self) -> List[Dict[str, Any]]:
        """every_frame: the points that did not bind: point, frame, x, y, reason."""

def read_points(points: str, frame: Optional[int] = None, first_frame: int = 0) -> Tracks:
    """`semsuper track --points`'s reader: a file (CSV x,y or frame,point,x,y; any tracks form)
    or "x,y;x,y", as tracks with each point at its query frame."""
def points_tracks(points: Any, frame: Optional[int] = None, first_frame: int = 0) -> Tracks:
    """Points to follow (read_points' forms, an (N, 2) array, a tracks dict) as query tracks."""
def read_tracks(path: PathLike, key: str = "gt", frame_ids: Optional[PathLike] = None) -> Tracks: ...
def write_tracks(path: PathLike, tracks: Tracks) -> None: ...

class Dataset:
    """A dataset folder of any layout semsuper reads (native, Python-SuPer). Frames are dicts:
    id, index, rgb (H, W, 3) float32 0-1, depth (H, W) float32 m (None without depth maps),
    labels (H, W) uint8, probabilities (C, H, W) float32, mask (H, W) uint8, right (H, W, 3)."""

    def __init__(self, path: PathLike, layout: str = "auto",
                 camera: Union[None, Camera, PathLike] = None, seg_model: str = "",
                 intrinsics_preset: str = "") -> None: ...
    def __len__(self) -> int: ...
    def __getitem__(self, index: int) -> Dict[str, Any]: ...
    def __iter__(self) -> Iterator[Dict[str, Any]]: ...
    def frame(self, index: int) -> Dict[str, Any]: ...
    @property
    def camera(self) -> Camera: ...
    @property
    def classes(self) -> List[ClassInfo]: ...
    @property
    def layout(self) -> str: ...  # "native" | "python-super"
    @property
    def root(self) -> os.PathLike[str]: ...
    @property
    def has_depth(self) -> bool: ...
    @property
    def frame_ids(self) -> List[int]: ...
    @property
    def tracks_file(self) -> Optional[os.PathLike[str]]: ...
    @property
    def ground_truth(self) -> Optional[Tracks]: ...  # checked against the dataset (OSError)

def synth(preset: str = "tiny", out: Optional[PathLike] = None, segmentation: str = "clean",
          seed: Optional[int] = None, frames: Optional[int] = None, width: Optional[int] = None,
          height: Optional[int] = None, force: bool = False) -> Any:
    """With `out`: writes the dataset there (as `semsuper synth`) and returns the path. Without:
    {"camera", "classes", "frames": [frame dicts + true_depth, true_labels], "ground_truth"}."""

def synth_presets() -> List[str]: ...

def evaluate(gt: Union[Tracks, PathLike], pred: Union[Tracks, PathLike],
             near_boundary_px: float = 10.0, points: Optional[Sequence[int]] = None,
             include_first_frame: bool = False, gt_key: str = "gt", pred_key: str = "super",
             gt_frame_ids: Optional[PathLike] = None,
             pred_frame_ids: Optional[PathLike] = None) -> Dict[str, Any]:
    """The figures of `semsuper eval GT PRED`: all / near_boundary {mean, std, count}, missing,
    points_without_prediction, per_frame {frame, points, error}, per_point {point, mean, std,
    count, near_boundary}; and as its summary.json: accuracy_rule, accuracy_2d (STIR: share
    within 4..64 px) {thresholds_px, within, average, count, missing}, accuracy_3d (2..32 mm,
    thresholds_mm; None without X, Y, Z), jaccard (TAP-Vid at 2..32 px) {thresholds_px, jaccard,
    average_jaccard, pts_within, average_pts_within, occlusion_accuracy, count, gt_visible,
    gt_occluded, missing}. Shares in [0, 1], None for no value."""

def render(surfels: Union[Tracker, Dict[str, npt.NDArray[Any]]], camera: Camera,
           pose: Optional[npt.ArrayLike] = None, classes: Optional[List[ClassInfo]] = None,
           device: Optional[Device] = None) -> Dict[str, npt.NDArray[Any]]:
    """colour, semantic, normal (H, W, 3); depth, confidence, radius (H, W) float32; label
    (H, W) uint8 (255: none); index (H, W) int64 (-1: none). pose: 4x4 T_camera_model."""

def orbit_pose(camera: Camera, target: Sequence[float], distance_m: float, yaw_deg: float,
               pitch_deg: float = 0.0) -> npt.NDArray[np.float64]: ...

def depth_from_stereo(left: npt.NDArray[Any], right: npt.NDArray[Any],
                      calibration: Union[Camera, PathLike, Sequence[PathLike]],
                      num_disparities: int = 128, block_size: int = 5, lr_check: bool = True,
                      fill_holes_px: int = 0) -> Dict[str, Any]:
    """A rectified pair -> {"depth" (H, W) m, "disparity" (H, W) px, 0 = invalid, "camera"}."""

def track_frames(tracker: Tracker, frames: Any,
                 ground_truth: Optional[Tracks] = None,
                 points: Optional[Tracks] = None) -> Dict[str, Any]: ...
def track_dataset(dataset: Union[Dataset, PathLike], method: str = "semantic-super",
                  config: Optional[PathLike] = None, params: Optional[Dict[str, Any]] = None,
                  device: Optional[Device] = None, frames: Optional[int] = None,
                  segmentation_model: Union[None, SegmentationModel, PathLike] = None,
                  points: Any = None, points_frame: Optional[int] = None
                  ) -> Dict[str, Any]: ...

def run_dataset(dataset: Union[Dataset, PathLike], method: str = "semantic-super",
                config: Optional[PathLike] = None, params: Optional[Dict[str, Any]] = None,
                device: Optional[Device] = None, frames: Union[None, int, str] = None,
                segmentation_model: Optional[PathLike] = None, points: Any = None,
                points_frame: Optional[int] = None, cycle: bool = False, strict: bool = False,
                summary: Optional[PathLike] = None) -> Dict[str, Any]:
    """`semsuper track DATA` through the same pipeline code (tool stage, unreadable frames,
    --cycle, summary.json)."""

class SegmentationModel:
    """A segmentation network exported by `semsuper segment train` (ONNX with semsuper
    metadata), run through OpenCV's DNN module."""

    def __init__(self, path: PathLike, backend: str = "cpu") -> None: ...
    def predict(self, rgb: npt.NDArray[Any],
                classes: Optional[Sequence[Union[str, ClassInfo]]] = None
                ) -> Dict[str, npt.NDArray[Any]]: ...  # probabilities (C, H, W), labels (H, W)
    @property
    def classes(self) -> List[str]: ...
    @property
    def architecture(self) -> str: ...
    @property
    def input_size(self) -> Tuple[int, int]: ...
    @property
    def mean(self) -> List[float]: ...
    @property
    def std(self) -> List[float]: ...
    @property
    def backend(self) -> str: ...
