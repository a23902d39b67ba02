"""What a model *is*: published tables in SI (:mod:`.tables`), anthropometry and scaling
(:mod:`.anthropometry`), the generated URDFs (:mod:`.urdf`), the muscle-file format
(:mod:`.muscle_file`) and the default muscle geometry (:mod:`.muscle_design`)."""
