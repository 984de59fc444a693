"""Camera tracking of the MIT-Skywalker's red heel marker (seed 002, camera paragraph near Fig. 5).

- :mod:`.camera` - the side-on pinhole model: pixels <-> metres in the sagittal plane, mid-exposure stamps;
- :mod:`.detector` - the red disc in one frame, gated by area and shape, with a sub-pixel centre;
- :mod:`.tracker` - the motion gate over frames; "lost" (None) rather than a wrong position;
- :mod:`.heel_path` and :mod:`.render` - synthetic frames with ground truth, through the same camera;
- :mod:`.video` - decoding a video file or a camera and tracking every frame.
"""

from cogait.estimation.heel_marker.camera import PinholeCamera
from cogait.estimation.heel_marker.detector import Candidate, DetectorSettings, detect
from cogait.estimation.heel_marker.tracker import Fix, HeelMarkerTracker, TrackerSettings

__all__ = ["Candidate", "DetectorSettings", "Fix", "HeelMarkerTracker", "PinholeCamera", "TrackerSettings",
           "detect"]
