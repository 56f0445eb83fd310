"""Pictures and meshes of an artifact."""
