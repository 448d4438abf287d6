"""What people look at: headless renders of a world (`render`), the preview pictures and the
critical configurations' pictures (`pictures`), the figures (`figures`), the self-contained HTML
page (`page`) and the report stage that writes them (`report`). Imports everything below it but
the CLI.
"""
