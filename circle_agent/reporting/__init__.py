"""Pictures and reports: drawing primitives, run figures, policy maps, video, dashboard."""
