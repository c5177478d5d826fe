# dy3dgs developer and research targets. Run `make setup` once inside an activated virtual environment.
PYTHON ?= python
PIP ?= $(PYTHON) -m pip
experiment ?= quick
repeats ?= 1
launcher ?= basic
SEQ ?=
# PyTorch's CPU-only wheels; `make setup` falls back to the default index where this one cannot be reached
TORCH_CPU_INDEX ?= https://download.pytorch.org/whl/cpu
# DSO, the peer of `method=dso`: an upstream checkout or tarball, an optional patch, and where to build it (the
# runner's default place for the program is $(DSO_OUT)/build/bin/dso_dataset)
DSO_SRC ?= ../shared/peers/dso/dso-7b0c99f.tar.gz
DSO_PATCH ?= $(wildcard ../shared/peers/dso/compat.patch)
DSO_OUT ?= $(or $(DY3DGS_CACHE),$(HOME)/.cache/dy3dgs)/dso

.PHONY: setup test test-slow bench ablation tables data clean-cache dso

setup:  ## torch 2.13.0's CPU build first (a bare `torch` pulls a CUDA build), then the package and its dev extras
	$(PIP) install --timeout 15 --retries 0 --index-url $(TORCH_CPU_INDEX) torch==2.13.0 || { \
	  echo "setup: $(TORCH_CPU_INDEX) cannot be reached; installing torch==2.13.0 from the default index" >&2; \
	  $(PIP) install torch==2.13.0; }
	$(PIP) install -e ".[dev]"
	@$(PYTHON) -c "import torch; print('setup: torch', torch.__version__, 'CPU build' if torch.version.cuda is None else 'CUDA ' + torch.version.cuda + ' build (several GB of GPU libraries)')"

test:  ## the fast suite: what .ci/run runs (under 15 minutes on 2 cores)
	$(PYTHON) -m pytest -q -x tests

test-slow:  ## slower checks and real-sequence regression gates (when data is present)
	$(PYTHON) -m pytest -q -m "slow" tests

bench:  ## speed and memory benchmarks (pytest-benchmark); prints the side-by-side ratios
	$(PYTHON) -m pytest -q benchmarks --benchmark-enable -s

ablation:  ## Hydra multirun sweep, resumable: make ablation experiment=quick [repeats=3] [launcher=parallel|slurm]
	$(PYTHON) -m dy3dgs.sweep experiment=$(experiment) repeats=$(repeats) launcher=$(launcher) $(OVERRIDES)

tables:  ## regenerate results/*.csv, *.tex, README.md from the committed records (results/records/*.jsonl) [RECORDS=records adds a local folder]
	$(PYTHON) -m dy3dgs.report.tables --records results/records $(RECORDS)

.PHONY: export-records
export-records:  ## commit a local folder's runs as results/records/<EXPERIMENT>.jsonl: make export-records RECORDS=records EXPERIMENT=synthetic
	@test -n "$(RECORDS)" -a -n "$(EXPERIMENT)" || { echo "usage: make export-records RECORDS=<records folder> EXPERIMENT=<name, e.g. synthetic>" >&2; exit 2; }
	$(PYTHON) -m dy3dgs.report.records export $(RECORDS) --experiment $(EXPERIMENT)

data:  ## download and verify sequences: make data SEQ="tum_fr3_walking_xyz bonn_balloon2"
	$(PYTHON) -m dy3dgs.cli download $(SEQ)

dso:  ## build DSO's dso_dataset without its GUI: make dso [DSO_SRC=checkout-or-tarball] [DSO_PATCH=file] [DSO_OUT=dir]
	scripts/build_dso.sh "$(DSO_SRC)" "$(DSO_OUT)" $(DSO_PATCH)
