"""Build tooling: the notebooks' runner and staging, the executed copies, the HTML report, the import graph."""
import sys

# nbformat (papermill, the reading copies, the report) imports jsonschema, whose optional "iri"
# format checker builds its grammar at import: about two seconds per process, twice per notebook.
# nbformat validates with fastjsonschema and no schema here uses "format" (as in uwm.schemas).
sys.modules.setdefault("rfc3987_syntax", None)
