"""The edges: joint CSVs, batch and stream mapping of files, the live Zenoh service."""
