site_name: prefex
site_description: Rapid online learning of hip exoskeleton assistance preferences
docs_dir: docs
strict: true
theme:
  name: material
  features:
    - navigation.sections
    - content.code.copy
markdown_extensions:
  - tables
  - admonition
  - toc:
      permalink: true
  - pymdownx.superfences
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
nav:
  - Home: index.md
  - Getting started: getting-started.md
  - Running a study:
      - A study day: study-day.md
      - Keys and the live screen: live-screen.md
      - Protocol files: protocol-files.md
      - Analysis and the report: analysis.md
      - LabRecorder and XDF: labrecorder.md
      - Watching live in Foxglove: foxglove.md
      - Designing a study: sweep.md
  - Devices:
      - Connecting the lab's exoskeleton: devices.md
      - A real exoskeleton over the network: network.md
      - Wire protocol: wire-protocol.md
      - Checking a device: device-check.md
  - Files and formats:
      - Overview: files.md
      - Session file: session-format.md
      - Analysis summary: summary-format.md
      - LSL streams: lsl-streams.md
      - What survives damage and full disks: robustness.md
  - Reference:
      - CLI: reference/cli.md
      - Session options: reference/session-options.md
      - Protocol keys: reference/protocol-keys.md
  - The learner:
      - How the learner works: learner.md
      - No preference, order bias, graded answers: learner-checks.md
      - Evaluation: evaluation.md
  - Development:
      - Developing prefex: development.md
      - Architecture: architecture.md
