"""`python -m picker_eval.campaign`: scripts/campaign.sh (picker_eval.campaign.cli)."""

from picker_eval.campaign.cli import main

raise SystemExit(main())
