# Copy to .github/workflows/fmu.yml in a project that uses the HP-AMD FMUs.
# Builds both FMUs, validates them with fmpy and checks a co-simulated peak.
name: HP-AMD FMUs
on: [push, pull_request]
jobs:
  fmu-check:
    runs-on: ubuntu-latest
    steps:
      - uses: actions/checkout@v4
      - uses: actions/setup-python@v5
        with:
          python-version: "3.11"
      - name: Install the toolbox (fmpy and pythonfmu come with it)
        run: python -m pip install .
      - name: Build, validate and co-simulate the FMUs
        run: python examples/ci/check_fmu.py --out fmus
      - name: Keep the built FMUs
        if: always()
        uses: actions/upload-artifact@v4
        with:
          name: hpamd-fmus
          path: fmus/*.fmu
