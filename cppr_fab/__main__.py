from cppr_fab.app.cli import run

if __name__ == "__main__":
    run()
