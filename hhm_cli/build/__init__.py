"""The offline build: workspaces, contact hulls, frames, transitions and the artifact
(eqs. 1-10, 20-21)."""
