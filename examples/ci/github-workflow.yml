# Copy to .github/workflows/hpamd-fmus.yml in a project that uses the HP-AMD FMUs,
# and check_fmu.py to ci/check_fmu.py in that project.  The toolbox is not published on
# a package index: it is installed from its git repository (set HPAMD_GIT below), into
# its own virtual environment, only to build the FMUs; the check itself runs with fmpy
# alone, as any FMI user would.  No compiler is installed and nothing is cached: the
# toolbox ships the FMUs' binaries for every platform (linux64 back to glibc 2.17,
# aarch64-linux, win64, darwin64), so the build takes seconds, and the check fails if an
# FMU lacks one.  The force limit (the MTS 244.11's 1.5 t) is what the force check
# holds the co-simulated force to.
name: HP-AMD FMUs
on: [push, pull_request]
env:
  HPAMD_GIT: https://github.com/OWNER/hpamd.git   # the toolbox's repository
  HPAMD_REF: main                                  # a branch, tag or commit
jobs:
  fmu-check:
    runs-on: ubuntu-latest
    steps:
      - uses: actions/checkout@v4
      - uses: actions/setup-python@v5
        with:
          python-version: "3.11"
      - name: Build the FMUs with the toolbox (installed from its repository)
        run: |
          python -m venv "$RUNNER_TEMP/hpamd"
          "$RUNNER_TEMP/hpamd/bin/python" -m pip install "hpamd @ git+${HPAMD_GIT}@${HPAMD_REF}"
          "$RUNNER_TEMP/hpamd/bin/hpamd" fmu build --out fmus --force-limit 14709.975
          # The El Centro 1940 N-S record shipped with the toolbox.
          "$RUNNER_TEMP/hpamd/bin/python" -c "import control_design, pathlib, shutil; shutil.copy(pathlib.Path(control_design.__file__).parent / 'data' / 'elcentro_1940_ns.csv', 'elcentro.csv')"
      - name: Validate and co-simulate the FMUs with fmpy alone
        run: |
          python -m venv "$RUNNER_TEMP/fmpy"
          "$RUNNER_TEMP/fmpy/bin/python" -m pip install "fmpy>=0.3.20,<0.4" numpy
          "$RUNNER_TEMP/fmpy/bin/python" ci/check_fmu.py fmus/HPAMDController.fmu fmus/HPAMDStructure.fmu --record elcentro.csv
      - name: Keep the built FMUs
        if: always()
        uses: actions/upload-artifact@v4
        with:
          name: hpamd-fmus
          path: fmus/*.fmu
