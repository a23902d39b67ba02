"""Data files shipped with hand_ocp (muscle file, published tables, task motions, OpenSim models)."""

from pathlib import Path

HERE = Path(__file__).parent


def osim_model(name):
    """Path of a shipped OpenSim model: ``osim_model("arm26")`` (see ``data/osim/README.md``)."""
    path = HERE / "osim" / f"{name}.osim"
    if not path.exists():
        shipped = sorted(p.stem for p in (HERE / "osim").glob("*.osim"))
        raise ValueError(f"no shipped OpenSim model {name!r}; shipped: {', '.join(shipped)}")
    return path
