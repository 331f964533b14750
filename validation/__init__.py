"""Physics validation: `checks` hold measured figures to thresholds (`make validate`); `studies` explore
(`make studies` lists them). Shared set-ups are in `validation.common`; figures are in VALIDATION.md."""
