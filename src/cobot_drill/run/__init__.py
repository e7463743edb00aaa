"""Running work: backends (:mod:`.backends`), output folders published atomically
(:mod:`.outputs`), the scripts' command line (:mod:`.cli`: :mod:`.converters`, :mod:`.exits`)."""
