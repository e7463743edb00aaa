"""Running work: backends over threads, processes or Ray (:mod:`.backends`); output folders
claimed, filled and published atomically (:mod:`.outputs`, with :mod:`.interrupts` and
:mod:`.mujoco_log`); the scripts' command line (:mod:`.cli`: :mod:`.converters` with the ranges of
:mod:`.quantities`, exit statuses and signals in :mod:`.exits`)."""
