"""A task plugin that registers a type a shipped task holds (tests/test_plugins.py): refused."""

from uvms_wbc.tasks import FramePositionTask, register_task


@register_task("frame_position")
class MyFramePosition(FramePositionTask):
    """The shipped task under its own type name: not allowed."""
