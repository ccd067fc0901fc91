"""The datasets that ship with the package (navenv/data/NAME.json: safety, safety700, polamp12,
safety-dynamic, polamp12-dynamic, the repository's datasets/ folder), found from any working
directory; and the package's rule for every path it takes (nonempty_path)."""
import os

DATA_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "data")


def shipped_datasets():
    """The names of the shipped datasets, sorted."""
    try:
        return sorted(f[:-5] for f in os.listdir(DATA_DIR) if f.endswith(".json"))
    except OSError:
        return []


def nonempty_path(path, what):
    """os.fspath(path); ValueError "empty path for WHAT" for "" (an unset variable must not mean
    the current directory or the defaults), as the C++ tools and file functions refuse it."""
    p = os.fspath(path)
    if len(p) == 0:
        raise ValueError(f"empty path for {what}")
    return p


def dataset_path(dataset):
    """The file of `dataset`: a path to a dataset JSON file, or the name of a shipped one
    ("safety700" -> <package>/data/safety700.json). Raises ValueError naming both when it is
    neither; what exists at the path is returned for the loader to check."""
    path = nonempty_path(dataset, "dataset")
    # Whatever is at the path (a FIFO, a device, a directory) goes to the C++ loader, which
    # refuses it at once and says what it is, rather than "no such file".
    if os.path.exists(path):
        return path
    shipped = os.path.join(DATA_DIR, path + ".json")
    if os.sep not in path and os.path.isfile(shipped):
        return shipped
    names = ", ".join(shipped_datasets()) or f"none in {DATA_DIR}"
    raise ValueError(f"dataset '{path}': no such file, nor a shipped dataset ({names})")
