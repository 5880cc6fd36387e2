"""Batch runs of whole dialogue scripts: a manifest of lines → DIR/<id>/ outputs and DIR/report.json, resumable,
on every core or a Dask cluster (`python -m expressive_speech batch`)."""
