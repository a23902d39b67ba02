"""Reporting on top of the models: thesis reference values (:mod:`.reference`), motions
(:mod:`.motions`), scenarios (:mod:`.scenarios`), validation numbers (:mod:`.validation`),
text (:mod:`.markdown`), figures (:mod:`.figures`), the pipeline (:mod:`.pipeline`), exports
(:mod:`.export`) and the demo (:mod:`.demo`). Nothing below this layer imports it."""
