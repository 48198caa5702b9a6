import { defineConfig } from 'vite';

// The page talks to the API with relative URLs (v1/...), so the same build works when
// wxroute-server serves it at / and behind nginx. For `npm run dev` / `npm run preview`,
// /v1 and /healthz are proxied to a running wxroute-server's HTTP port (WXROUTE_API).
const api = process.env.WXROUTE_API ?? 'http://127.0.0.1:8080';
const proxy = {
  '/v1': { target: api, changeOrigin: true },
  '/healthz': { target: api, changeOrigin: true },
};

export default defineConfig({
  base: './',
  build: {
    outDir: 'dist',
    emptyOutDir: true,
    sourcemap: false,
    chunkSizeWarningLimit: 400,
    target: 'es2020',
  },
  server: { host: '127.0.0.1', proxy },
  preview: { host: '127.0.0.1', proxy },
});
