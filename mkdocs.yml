site_name: mechsyn
site_description: Design and synthesis of planar parallel mechanisms
docs_dir: docs
strict: true
theme:
  name: material
  features: [navigation.sections, content.code.copy]
markdown_extensions: [tables, admonition, toc]
plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: [src]
          options:
            docstring_style: numpy
            show_source: false
            show_signature_annotations: true
            separate_signature: true
nav:
  - Home: index.md
  - Conventions: conventions.md
  - Guides:
      - equilibria: commands/equilibria.md
      - simulate and control: commands/simulate-control.md
      - branches and switching: commands/branches.md
      - synthesize: commands/synthesize.md
      - balance: commands/balance.md
      - dof: commands/dof.md
      - sweep: commands/sweep.md
      - tolerance: commands/tolerance.md
      - MuJoCo: commands/mujoco.md
  - Spec reference: spec.md
  - Python API: python.md
  - API reference: api.md
  - Theory:
      - The spring potential: theory/potential.md
      - The equilibrium search: theory/equilibria.md
      - The certificate: theory/certificate.md
      - Loads and gravity: theory/loads.md
      - Energy barriers: theory/barriers.md
      - Robust synthesis: theory/robust-synthesis.md
      - Tolerance analysis: theory/tolerance.md
      - Equations of motion: theory/dynamics.md
      - Branches and switching: theory/branches.md
      - Synthesis: theory/synthesis.md
      - The reactionless 3-RRR: theory/balancing.md
      - Mobility: theory/mobility.md
      - MuJoCo: theory/mujoco.md
  - Performance: performance.md
  - Layout of the code: layout.md
validation:
  # links to the gallery (outputs/), the README and the sources lie outside docs/: they resolve in the
  # repository, and tests/test_docs.py checks that every one of them points at a file that exists
  links:
    not_found: info
    absolute_links: warn
    unrecognized_links: info
