"""A task plugin that loads in the process that reads the scenario but not in a child process such as a sweep's
dask worker (tests/test_plugins.py): there it raises ImportError, as a plugin whose dependency a worker machine
lacks would."""

import multiprocessing

if multiprocessing.parent_process() is not None:
    raise ImportError("a dependency of this plugin is not installed here")

from uvms_wbc.tasks import FramePositionTask, register_task


@register_task("client_only_position")
class ClientOnlyPosition(FramePositionTask):
    """The shipped frame_position task under another type name, loadable only in the main process."""
