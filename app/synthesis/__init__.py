"""Grasp search on top of the core pipeline: candidates around an object, checked cheap first, ranked, refined."""

from app.synthesis.checks import STAGES, Conditions, Outcome
from app.synthesis.palm import PalmFrame, palm_frames
from app.synthesis.preshapes import Preshape, preshapes
from app.synthesis.ranking import METRICS, metric_value
from app.synthesis.search import FoundGrasp, SearchProgress, SearchResult, SearchSettings, search_grasps

__all__ = [
    "METRICS",
    "STAGES",
    "Conditions",
    "FoundGrasp",
    "Outcome",
    "PalmFrame",
    "Preshape",
    "SearchProgress",
    "SearchResult",
    "SearchSettings",
    "metric_value",
    "palm_frames",
    "preshapes",
    "search_grasps",
]
