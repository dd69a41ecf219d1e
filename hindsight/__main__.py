from hindsight.cli import main

raise SystemExit(main())
