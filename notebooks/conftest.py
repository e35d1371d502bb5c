"""Keep what nbval executed, so that the book build does not execute it again.

With ``--nbval-jupyter-cache=DIR``, every notebook whose code cells all passed under
nbval is stored, with the outputs its kernel sent, in the jupyter-cache at ``DIR``.
A book build with ``execute_notebooks: cache`` and ``cache: DIR`` then renders those
outputs (myst-nb matches a notebook by the hash of its code) instead of executing the
notebook a second time. ``make test`` runs the two in this order.

The outputs are assembled from the kernel's messages by nbclient's own message
handling, which is what myst-nb runs when it executes a notebook: display data keep
their metadata and MIME bundles (the glue keys), streams stay as the kernel sent
them, display updates and widget state are applied. nbval's own record of a cell
merges streams, so a page rendered from it could differ from a direct build. For the
same reason the cells are sent to the kernel as nbclient sends them, with history
stored: without it IPython shows the value of a last line that ends in ";".
A notebook with a failed, skipped or deselected cell is not stored: a build from the
cache then executes it itself (and fails on it).
"""

import copy
import time

import pytest
from jupyter_cache import get_cache
from jupyter_cache.base import CacheBundleIn
from nbclient import NotebookClient
from nbclient.exceptions import CellExecutionComplete
from nbval.plugin import IPyNbCell

# How long to wait for the kernel's answer to the kernel_info request (seconds).
KERNEL_INFO_TIMEOUT = 60


def pytest_addoption(parser):
    parser.getgroup("nbval").addoption(
        "--nbval-jupyter-cache",
        metavar="DIR",
        help="store each notebook whose cells all passed, with its outputs, in the "
        "jupyter-cache at DIR (for a book build with execute_notebooks: cache)",
    )


def pytest_configure(config):
    directory = config.getoption("nbval_jupyter_cache")
    if directory:
        if not (config.option.nbval or config.option.nbval_lax):
            raise pytest.UsageError("--nbval-jupyter-cache needs --nbval or --nbval-lax")
        config.pluginmanager.register(ExecutedNotebooks(directory), "nbval-jupyter-cache")


class _Notebook:
    """One notebook as nbval runs it: a copy of it that receives the outputs."""

    def __init__(self, file):
        self.uri = str(file.path)
        self.nb = copy.deepcopy(file.nb)
        self.code_cells = [i for i, cell in enumerate(self.nb.cells) if cell.cell_type == "code"]
        # As myst-nb runs it (through jupyter-cache): no timing metadata on the cells.
        self.client = NotebookClient(self.nb, record_timing=False)
        self.has_language_info = False
        self.passed = set()
        self.failed = False
        self.seconds = 0.0


class ExecutedNotebooks:
    """Collect the outputs of every nbval cell; store each notebook after its last cell."""

    def __init__(self, directory):
        self.directory = directory
        self.notebooks = {}

    @pytest.hookimpl(wrapper=True)
    def pytest_runtest_protocol(self, item):
        if not isinstance(item, IPyNbCell):
            return (yield)
        if item.parent.nodeid not in self.notebooks:
            self.notebooks[item.parent.nodeid] = _Notebook(item.parent)
        notebook = self.notebooks[item.parent.nodeid]
        start = time.perf_counter()
        try:
            result = yield
        finally:
            # Setup and teardown included: the kernel's start and stop, as in nbclient.
            notebook.seconds += time.perf_counter() - start
        if item.cell_num == len(notebook.code_cells) - 1:
            self._store(notebook)
        return result

    @pytest.hookimpl(wrapper=True)
    def pytest_runtest_call(self, item):
        if not isinstance(item, IPyNbCell):
            return (yield)
        notebook = self.notebooks[item.parent.nodeid]
        kernel = item.parent.kernel
        requests, messages = [], []
        get_message = kernel.get_message

        def record_request(cell_input, allow_stdin=None):
            # As nbclient: with history stored, which IPython reads to silence the value
            # of a last line that ends in ";" (nbval stores none).
            requests.append(kernel.kc.execute(
                cell_input, store_history=True, allow_stdin=False, stop_on_error=False))
            return requests[-1]

        def record_message(stream, timeout=None):
            message = get_message(stream, timeout=timeout)
            if stream == "iopub":
                messages.append(message)
            return message

        kernel.execute_cell_input, kernel.get_message = record_request, record_message
        try:
            result = yield
        finally:
            del kernel.execute_cell_input, kernel.get_message
        _add_outputs(notebook, item.cell_num, requests, messages)
        if not notebook.has_language_info:
            # nbclient sets language_info from the kernel: it names the page's code lexer.
            reply = kernel.kc.kernel_info(reply=True, timeout=KERNEL_INFO_TIMEOUT)
            notebook.nb.metadata["language_info"] = reply["content"]["language_info"]
            notebook.has_language_info = True
        return result

    def pytest_runtest_logreport(self, report):
        notebook = self.notebooks.get(report.nodeid.rpartition("::")[0])
        if notebook is None:
            return
        if report.failed:
            notebook.failed = True
        elif report.when == "call" and report.passed:
            notebook.passed.add(report.nodeid)

    def _store(self, notebook):
        """Cache the notebook if all its cells passed.

        Stored as soon as it has run: the record's time is the "Modified" column of the
        book's execution table, as the end of an execution is in a direct build.
        """
        if notebook.failed or len(notebook.passed) < len(notebook.code_cells):
            return
        notebook.client.set_widgets_metadata()
        get_cache(self.directory).cache_notebook_bundle(
            CacheBundleIn(notebook.nb, notebook.uri, data={"execution_seconds": notebook.seconds}),
            check_validity=False,
            overwrite=True,
        )


def _add_outputs(notebook, cell_num, requests, messages):
    """Give code cell ``cell_num`` the outputs nbclient makes of the same messages."""
    index = notebook.code_cells[cell_num]
    cell = notebook.nb.cells[index]
    client = notebook.client
    cell.outputs, cell.execution_count = [], None
    if not cell.source.strip() or client.skip_cells_with_tag in cell.metadata.get("tags", []):
        return  # cells that nbclient does not execute
    client.clear_before_next_output = False
    for message in messages:
        if message["parent_header"].get("msg_id") in requests:
            try:
                client.process_message(message, cell, index)
            except CellExecutionComplete:
                pass
    client.code_cells_executed += 1
    cell.execution_count = client.code_cells_executed
    for output in cell.outputs:
        if output.output_type == "execute_result":
            output.execution_count = cell.execution_count
