"""The workers: one package per worker (pure algorithm modules, a thin worker adapter), the worker harness and the
``pushlab`` command."""
