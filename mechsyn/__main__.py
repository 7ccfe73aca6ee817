from mechsyn.cli.app import main

main()
