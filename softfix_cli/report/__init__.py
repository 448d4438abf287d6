"""What people look at: headless renders of a world (`render`), the preview pictures and the
critical configurations' pictures (`pictures`), and the report stage: figures and a
self-contained index.html (`report`). Imports everything below it but the CLI.
"""
