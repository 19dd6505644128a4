"""The PyTorch model of holocl's SLFH forward lives in bench/peers/slfh_model.py, shared with the PyTorch peer
bench (bench/peers/torch_slfh.py), so the tests and the bench check and time one formulation."""
import pathlib
import sys

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[3] / "bench" / "peers"))
from slfh_model import intensities, intensity, loss, pupil_transfer, spectrum, transfers  # noqa: E402,F401
