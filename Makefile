# Paper reproduction through the mdslip CLI, inside the venv that ./dev creates.
#   make reproduce        - the committed docs/reproduction.md: Sect. 5 campaigns at the paper's
#                           size (Tables 4-7), DoA, energy, the issue 9 terrain family (10 x 10
#                           ICs), the report; about 1-1.5 h on 2 cores (benchmarks/RESULTS.md)
#   make reproduce-quick  - the same at reduced size (10 x 10 ICs, 100 + 100 strides)
#   make reproduce-reduced - a medium size (30 x 30 ICs, 100 + 100 strides, 5 deadbeat strides)
# Interrupted runs resume from the chunks saved in $(OUT); WORKERS=N limits the processes.
DEV := ./dev
OUT ?= out/reproduction
QUICK_OUT ?= out/reproduction-quick
WORKERS ?=
WFLAG := $(if $(WORKERS),--workers $(WORKERS),)

.PHONY: reproduce reproduce-quick reproduce-reduced
REDUCED_OUT ?= out/reproduction-medium
RED := --grid 30 30 --out $(REDUCED_OUT) $(WFLAG)

FAMILY := --grid 10 10 --terrain-family 8 --seed 0 --out $(OUT)/family $(WFLAG)

reproduce:
	$(DEV) mdslip campaign --table 4 --out $(OUT) $(WFLAG)
	$(DEV) mdslip campaign --table 7 --out $(OUT) $(WFLAG)
	$(DEV) mdslip doa --out $(OUT) $(WFLAG)
	$(DEV) mdslip energy --out $(OUT) $(WFLAG)
	$(DEV) mdslip campaign --table 4 $(FAMILY) --strides 100 --flat-strides 100 --chunk 300
	$(DEV) mdslip campaign --table 7 $(FAMILY) --deadbeat-strides 5 --planner blind
	$(DEV) mdslip report --out $(OUT)

reproduce-quick:
	$(DEV) mdslip campaign --table 4 --quick --out $(QUICK_OUT) $(WFLAG)
	$(DEV) mdslip campaign --table 7 --quick --out $(QUICK_OUT) $(WFLAG)
	$(DEV) mdslip doa --quick --out $(QUICK_OUT) $(WFLAG)
	$(DEV) mdslip energy --quick --out $(QUICK_OUT) $(WFLAG)
	$(DEV) mdslip report --out $(QUICK_OUT)

reproduce-reduced:
	$(DEV) mdslip campaign --table 4 $(RED) --strides 100 --flat-strides 100
	$(DEV) mdslip campaign --table 7 $(RED) --deadbeat-strides 5
	$(DEV) mdslip doa $(RED) --strides 200
	$(DEV) mdslip energy $(RED)
	$(DEV) mdslip report --out $(REDUCED_OUT)
