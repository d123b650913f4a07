"""Rendering: MP4 videos of a weld pass (MuJoCo offscreen) and static matplotlib plots.

Set ``MUJOCO_GL=egl`` (or ``osmesa``) before ``mujoco`` is first imported on a headless machine.
"""
from .pass_inputs import BeadPath, Frames, Overlay
from .plots import plot_joints, plot_series, plot_tool_paths
from .video import (RenderStats, VideoSettings, default_progress, extract_frames,
                    render_pass)

__all__ = ["BeadPath", "Frames", "Overlay", "RenderStats", "VideoSettings", "default_progress",
           "extract_frames", "plot_joints", "plot_series", "plot_tool_paths", "render_pass"]
