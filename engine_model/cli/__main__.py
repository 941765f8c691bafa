"""python -m engine_model.cli COMMAND ..."""
from . import main

main(prog_name="engine-model")
