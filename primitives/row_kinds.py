"""The kinds of standard task a primitive's task table evaluates (``Task.ROW_KIND``, ``task_table``)."""

COM, POSITION, ORIENTATION, GAZE, JOINTS = range(5)
