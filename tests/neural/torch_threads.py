"""One PyTorch thread for the neural tests: their networks are small, and
PyTorch's threads only contend with each other (and with anything else on
the machine) there.

A module of its own, imported by each test module, not a ``conftest.py``:
the tests one folder up import their helpers from their own ``conftest`` by
that name, which a second ``conftest`` module would shadow.
"""

import pytest


@pytest.fixture(scope="module", autouse=True)
def one_torch_thread():
    try:
        import torch
    except ImportError:
        yield
        return
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)
