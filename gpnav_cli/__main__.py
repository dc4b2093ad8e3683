from gpnav_cli.main import app

app(prog_name="gpnav")
