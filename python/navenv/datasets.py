"""The datasets that ship with the package (navenv/data/NAME.json: safety, safety700, polamp12,
the repository's datasets/ folder), found from any working directory."""
import os

DATA_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data")


def shipped_datasets():
    """The names of the shipped datasets, sorted."""
    try:
        return sorted(f[:-5] for f in os.listdir(DATA_DIR) if f.endswith(".json"))
    except OSError:
        return []


def dataset_path(dataset):
    """The file of `dataset`: a path to a dataset JSON file, or the name of a shipped one
    ("safety700" -> <package>/data/safety700.json). Raises ValueError naming both when it is
    neither."""
    path = os.fspath(dataset)
    if os.path.isfile(path):
        return path
    shipped = os.path.join(DATA_DIR, path + ".json")
    if os.sep not in path and os.path.isfile(shipped):
        return shipped
    names = ", ".join(shipped_datasets()) or f"none in {DATA_DIR}"
    raise ValueError(f"dataset '{path}': no such file, nor a shipped dataset ({names})")
