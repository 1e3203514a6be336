"""Pictures and reports: run figures, policy maps, video, statistics, the dashboard."""
