// The GUI is served by `cleftplate serve` from web/dist; `npm run dev` serves it with the API
// proxied to a server on port 8080.
import { defineConfig } from 'vite';

export default defineConfig({
  base: './',
  build: { outDir: 'dist', emptyOutDir: true, chunkSizeWarningLimit: 1000 },
  server: { proxy: { '/api': 'http://127.0.0.1:8080' } },
});
