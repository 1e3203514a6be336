site_name: circle_agent
site_description: DQN drives a simulated TurtleBot around a circle (dm_control, TorchRL, Hydra)
docs_dir: docs
site_dir: outputs/site
nav:
  - Home: index.md
  - User guide: guide.md
  - Reproducing the report: report.md
  - Studies: studies.md
  - Results: results.md
  - History: history.md
  - Goals and hindsight: goals.md
  - The talks: talks.md
  - Architecture: architecture.md
validation:
  links:
    # Pages link to the repository's own files (../BENCHMARKS.md, ../conf/...), which the
    # site does not hold; links between pages and to their anchors are checked.
    not_found: info
    anchors: warn
