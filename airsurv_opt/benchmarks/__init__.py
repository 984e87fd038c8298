"""Benchmark suites, one module each; the family registry (``airsurv_opt.families``) names them.

Each suite writes its table (markdown + JSON, with machine and date) to the folder it is given
and streams per-instance records to a JSON-lines file there, so an interrupted run resumes.
"""
