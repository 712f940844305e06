"""Build tooling: the notebooks' runner and staging, the executed copies, the HTML report, the import graph."""
